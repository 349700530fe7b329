"""`rtcn compare` over two real checkpoints (the floors replayed once and shared, the comparison table's rows
from each run's metrics.json) and `rtcn episodes` against the dataset's own episode table."""

import math
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import collect_tiny

import rtcn.eval.cross_robot
import rtcn.eval.floor_cache
from rtcn.cli.compare import COMPARISON_FILE
from rtcn.cli.main import main as rtcn_main
from rtcn.data.episodes import load_episode
from rtcn.data.index import read_index
from rtcn.errors import RtcnError
from rtcn.eval.compare import comparison_table
from rtcn.eval.cross_robot import METRICS_FILE
from rtcn.eval.floor_cache import FLOOR_CACHE_FILE, FloorCache, FloorKey
from rtcn.eval.metrics_schema import EvalMetrics
from rtcn.metrics import error_stats_cm
from rtcn.sim.lead import CONTROLLER_LEAD_FRAMES
from rtcn.sim.replay import replay_trajectory

TARGETS = ["Sawyer", "Jaco"]
EPISODE = 0  # the tiny dataset's Panda episode
RUNS = ("early", "late")


@pytest.fixture(scope="module")
def two_checkpoints(tiny_run) -> dict[str, Path]:
    """Steps 1 and 2 of the shared 2-step lerobot-train run: two different policies for one training's cost."""
    steps = (1, 2)
    return {
        name: tiny_run / "checkpoints" / f"{step:06d}" / "pretrained_model"
        for name, step in zip(RUNS, steps, strict=True)
    }


class ReplayCounter:
    """Wraps the real `replay_trajectory` where the eval calls it, recording (robot, path, rendered cameras)."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, np.ndarray, tuple[str, ...]]] = []

    def __call__(self, robot, targets, gripper=None, cameras=("front", "side"), *args, **kwargs):
        self.calls.append((robot, np.array(targets, dtype=np.float64), tuple(cameras)))
        return replay_trajectory(robot, targets, gripper, cameras, *args, **kwargs)

    def replays_of(self, path: np.ndarray, robot: str) -> int:
        return sum(1 for r, p, _ in self.calls if r == robot and p.shape == path.shape and np.array_equal(p, path))


@pytest.fixture(scope="module")
def compared(tiny_dataset, two_checkpoints, tmp_path_factory) -> tuple[Path, ReplayCounter]:
    """`rtcn compare --policy early=... --policy late=...` on one episode x two targets, replays counted."""
    _, root = tiny_dataset
    out = tmp_path_factory.mktemp("compare") / "out"
    counter = ReplayCounter()
    argv = ["compare", "--root", str(root), "--out", str(out), "--episodes", str(EPISODE), "--targets", *TARGETS]
    argv += [arg for name in RUNS for arg in ("--policy", f"{name}={two_checkpoints[name]}")]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rtcn.eval.floor_cache, "replay_trajectory", counter)
        mp.setattr(rtcn.eval.cross_robot, "replay_trajectory", counter)
        assert rtcn_main(argv) == 0
    return out, counter


def test_compare_replays_each_floor_once_and_shares_it(compared, tiny_dataset):
    out, counter = compared
    repo_id, root = tiny_dataset
    true = np.asarray(load_episode(root, EPISODE, repo_id).eef_pos, dtype=np.float64)
    runs = {name: EvalMetrics.load(out / name / METRICS_FILE) for name in RUNS}
    for target in TARGETS:
        # Two policies, one replay of each floor: at the arm's lead and uncompensated (lead 0).
        assert counter.replays_of(true, target) == 2, target
    # Every other replay is per policy: per pair, the imitation and the mean-position, unsmoothed and causal
    # baselines.
    assert len(counter.calls) == 2 * len(TARGETS) + len(RUNS) * len(TARGETS) * 4
    index = read_index(root, repo_id)
    gripper = runs["early"].policy.held_gripper
    for target in TARGETS:
        # What uncached floor replays give, computed here without the eval: by default at the arm's lead.
        expected = {}
        for kind, lead in (("floor_cm", None), ("floor_uncompensated_cm", 0.0)):
            held = np.full(len(true), gripper)
            achieved = replay_trajectory(target, true, held, [], index.image_size, fps=index.fps, lead=lead)
            expected[kind] = error_stats_cm(achieved.achieved, true)
        assert expected["floor_cm"]["mean"] < expected["floor_uncompensated_cm"]["mean"], target
        for name in RUNS:
            (pair,) = [p for p in runs[name].pairs if p.target == target]
            assert asdict(pair.floor_cm) == expected["floor_cm"], (name, target)
            assert asdict(pair.floor_uncompensated_cm) == expected["floor_uncompensated_cm"], (name, target)
            assert runs[name].lead_frames[target] == CONTROLLER_LEAD_FRAMES[target]
    early, late = runs["early"].aggregate.overall, runs["late"].aggregate.overall
    assert early.floor_cm == late.floor_cm
    assert early.prediction_cm != late.prediction_cm  # the two checkpoints are different policies

    # The floors persist: a rerun into the same OUT answers them from OUT/floor_cache.json, replaying nothing.
    cache, before = FloorCache(out / FLOOR_CACHE_FILE), len(counter.calls)
    assert len(cache) == 2 * len(TARGETS)
    for target in TARGETS:
        (pair,) = [p for p in runs["late"].pairs if p.target == target]
        for lead, floor in ((CONTROLLER_LEAD_FRAMES[target], pair.floor_cm), (0.0, pair.floor_uncompensated_cm)):
            key = FloorKey.of(repo_id, EPISODE, target, index.fps, gripper, lead, true)
            assert error_stats_cm(cache.achieved(key, true, index.image_size), true) == asdict(floor)
    assert cache.replays == 0 and len(counter.calls) == before


def test_comparison_md_has_one_row_per_run_from_its_metrics(compared):
    """Each column holds the number its header names, and says which path it measures: the one robot B
    followed (smoothed at the eval's default 2 Hz) or the raw per-frame prediction (the `unsmoothed` baseline)."""
    out, _ = compared
    lines = (out / COMPARISON_FILE).read_text().splitlines()
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = {
        r[0]: r for r in ([c.strip() for c in line.strip("|").split("|")] for line in lines[2:] if line.startswith("|"))
    }
    assert list(rows) == list(RUNS)
    for name in RUNS:
        m = EvalMetrics.load(out / name / METRICS_FILE)
        assert m.config["smoothing_hz"] == 2.0
        overall, emb = m.aggregate.overall, m.aggregate.embedding.source_vs_imitation
        raw = overall.baselines["unsmoothed"]
        expected = {
            "sources": "Panda",
            "episodes": "1",
            "prediction median, smoothed 2 Hz (cm)": overall.prediction_cm.median,
            "prediction mean, smoothed 2 Hz (cm)": overall.prediction_cm.mean,
            "imitation mean, smoothed 2 Hz (cm)": overall.imitation_cm.mean,
            "prediction mean, raw (cm)": raw.prediction_cm.mean,
            "imitation mean, raw (cm)": raw.imitation_cm.mean,
            "floor mean (cm)": overall.floor_cm.mean,
            "floor at lead 0 (cm)": overall.floor_uncompensated_cm.mean,
            "imitation / floor, smoothed 2 Hz": overall.imitation_over_floor,
            "mean-position prediction (cm)": overall.baselines["mean_position"].prediction_cm.mean,
            "alignment error (rendered pairs)": emb.alignment_error,
            "Kendall's tau (rendered pairs)": emb.kendall_tau,
        }
        shown = dict(zip(header[1:], rows[name][1:], strict=True))
        assert list(shown) == list(expected)
        for column, value in expected.items():
            if isinstance(value, str):
                assert shown[column] == value, column
            else:  # the table rounds to 3 significant digits: within half a unit of the third one
                assert float(shown[column]) == pytest.approx(value, rel=5e-3), column
        assert overall.prediction_cm.mean != raw.prediction_cm.mean  # the two columns are two paths
    assert f"`{out / 'early'}/report.md`" in "\n".join(lines)


def test_comparison_table_labels_raw_runs_and_refuses_mixed_cutoffs(compared):
    """A run at `--smoothing-hz 0` hands robot B the raw path: its headline columns say raw, with no second
    raw column; runs at two cutoffs cannot share one set of labels."""
    out, _ = compared
    early, late = (EvalMetrics.load(out / name / METRICS_FILE) for name in RUNS)
    late.config["smoothing_hz"] = 0.0
    table = comparison_table({"late": late})
    assert "prediction mean, raw (cm)" in table and "smoothed" not in table
    with pytest.raises(RtcnError, match="different --smoothing-hz"):
        comparison_table({"early": early, "late": late})


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--policy", "early"], "--policy 'early': expected NAME=CKPT"),
        (["--loo", "Jaco=x"], "--loo 'Jaco=x': expected ROBOT=NAME=CKPT"),
        (
            ["--loo", "Baxter=x=runs/x"],
            "unknown robot 'Baxter'; valid: Panda, Sawyer, IIWA, Jaco, Kinova3, UR5e, Arx5, VX300S, Generated",
        ),
        (
            ["--policy", "a=runs/a", "--targets", "R2D2"],
            "unknown robot 'R2D2'; valid: Panda, Sawyer, IIWA, Jaco, Kinova3, UR5e, Arx5, VX300S, Generated",
        ),
        ([], "nothing to compare: pass --policy NAME=CKPT and/or --loo ROBOT=NAME=CKPT"),
    ],
)
def test_compare_bad_input_is_one_line(argv, message, tmp_path, capsys):
    assert rtcn_main(["compare", "--root", str(tmp_path), "--out", str(tmp_path / "out"), *argv]) == 2
    assert capsys.readouterr().err == f"rtcn compare: error: {message}\n"
    assert not (tmp_path / "out").exists()  # refused before any run


# --- rtcn episodes ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def three_per_robot(tmp_path_factory) -> Path:
    """Panda and Jaco, 3 short episodes each (a split needs more than one episode per robot to mean much)."""
    root = tmp_path_factory.mktemp("episodes") / "dataset"
    collect_tiny(
        root, "local/rtcn_eps", robots=["Panda", "Jaco"], episodes=3, frames=3, image_size=32, cameras=["front"]
    )
    return root


def _episode_table(root: Path) -> dict[int, str]:
    """Episode index -> robot, read straight from LeRobot's meta/episodes parquet (the task names the robot)."""
    table = pd.concat(pd.read_parquet(f) for f in sorted((root / "meta" / "episodes").rglob("*.parquet")))
    return {int(ep): tasks[0].split(":")[0] for ep, tasks in zip(table["episode_index"], table["tasks"], strict=True)}


def _printed(capsys, *argv: str) -> list[int]:
    assert rtcn_main(["episodes", *argv]) == 0
    return [int(v) for v in capsys.readouterr().out.strip().split(",")]


@pytest.mark.parametrize("split", [0.1, 0.5])
def test_episodes_held_out_follows_lerobot_split(three_per_robot, split, capsys):
    by_robot: dict[str, list[int]] = {}
    for ep, robot in sorted(_episode_table(three_per_robot).items()):
        by_robot.setdefault(robot, []).append(ep)
    # LeRobot's eval_split: the last ceil(n * split) episodes of each task are held out.
    expected = sorted(ep for eps in by_robot.values() for ep in eps[len(eps) - math.ceil(len(eps) * split) :])
    assert len(expected) == 2 * math.ceil(3 * split)
    assert _printed(capsys, "--root", str(three_per_robot), "--held-out", str(split)) == expected


def test_episodes_exclude_robot_and_unknown_robot(three_per_robot, capsys):
    table = _episode_table(three_per_robot)
    assert set(table.values()) == {"Panda", "Jaco"}
    expected = [ep for ep, robot in sorted(table.items()) if robot != "Jaco"]
    assert _printed(capsys, "--root", str(three_per_robot), "--exclude-robot", "Jaco") == expected
    assert rtcn_main(["episodes", "--root", str(three_per_robot), "--exclude-robot", "Baxter"]) == 2
    assert (
        capsys.readouterr().err
        == "rtcn episodes: error: unknown robot 'Baxter'; valid: Panda, Sawyer, IIWA, Jaco, Kinova3, UR5e, Arx5, VX300S, Generated\n"
    )
