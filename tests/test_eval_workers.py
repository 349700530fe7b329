"""`rtcn eval --workers N`: the source episodes spread over N processes give the numbers of one process, bit
for bit, and the floors the workers replay reach the (shared) floor cache."""

import json
import os

import numpy as np
import pytest

from rtcn.cli.main import main as rtcn_main
from rtcn.eval.cross_robot import METRICS_FILE, CrossRobotEvalConfig, run_eval
from rtcn.eval.floor_cache import FloorCache
from rtcn.pretrained import DEFAULT_POLICY
from rtcn.workers import AUTO_WORKERS, worker_count

# Three source episodes over two workers: one worker takes two, so they arrive out of episode order.
EPISODES = [0, 1, 2]  # the tiny dataset's Panda, Sawyer and IIWA episodes
TARGETS = ["Sawyer"]  # one target: the split is over source episodes, and every pair is rendered (one per arm)


def test_two_workers_write_the_numbers_of_one_and_hand_their_floors_to_the_cache(tiny_dataset, tmp_path):
    """`--workers 2` writes the numbers of `--workers 1`, bit for bit; and each worker starts from the cache's
    floors and returns those it replayed: given a cache holding some of the floors (as `rtcn compare`'s runs
    after the first do), the workers replay only the others, and the cache ends holding all of them."""
    _, root = tiny_dataset
    # The shipped policy, with its own checkpoint as the supervised baseline too, so every baseline runs in the
    # workers.
    cfg = CrossRobotEvalConfig(
        policy=str(DEFAULT_POLICY),
        baseline_policy=str(DEFAULT_POLICY),
        root=root,
        out=tmp_path / "w1",
        episodes=EPISODES,
        targets=TARGETS,
        workers=1,
    )
    pairs = len(EPISODES) * len(TARGETS)
    every = FloorCache()
    run_eval(cfg, every)  # what `rtcn eval --workers 1` runs: every floor, some of them for the workers' run
    assert every.replays == len(every) == 2 * pairs  # each pair a floor at the arm's lead and at lead 0
    one = json.loads((cfg.out / METRICS_FILE).read_text())
    some = dict(list(every.known().items())[:pairs])
    floors = FloorCache.holding(some)
    cfg.out, cfg.workers = tmp_path / "w2", 2
    run_eval(cfg, floors)  # what `rtcn eval --workers 2` runs, with a cache this test keeps
    two = json.loads((cfg.out / METRICS_FILE).read_text())
    assert (one["config"]["workers"], two["config"]["workers"]) == (1, 2)
    del one["config"], two["config"]  # the flags as given: the worker count, and the out folder
    assert len(two["pairs"]) == pairs
    assert [p["episode"] for p in two["pairs"]] == [e for e in EPISODES for _ in TARGETS]
    # Exact equality of every number (floats compared bit for bit), not approximate.
    assert json.dumps(two, sort_keys=True) == json.dumps(one, sort_keys=True)
    assert floors.replays == 2 * pairs - len(some) and len(floors) == 2 * pairs
    for name, achieved in every.known().items():
        assert np.array_equal(floors.known()[name], achieved), name


def test_unset_workers_is_one_per_core_up_to_the_cap_and_never_more_than_the_episodes():
    cores = len(os.sched_getaffinity(0))  # the cores this process may run on, not the machine's count
    assert worker_count(None, 100) == min(cores, AUTO_WORKERS)
    assert worker_count(None, 1) == 1
    assert worker_count(3, 2) == 2 and worker_count(3, 100) == 3


@pytest.mark.parametrize("workers", ["0", "-2"])
def test_bad_worker_count_is_one_line(tiny_dataset, tmp_path, capsys, workers):
    _, root = tiny_dataset
    argv = ["eval", "--policy", str(DEFAULT_POLICY), "--root", str(root), "--out", str(tmp_path), "--workers", workers]
    assert rtcn_main(argv) == 2
    assert capsys.readouterr().err.strip() == f"rtcn eval: error: --workers must be positive, got {workers}"
