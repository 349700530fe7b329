"""Collection under faults, for real: kill -INT/-TERM/-KILL and --resume, failing episodes, shards + merge.

Every run is a real `rtcn collect` process (robosuite, EGL rendering, LeRobotDataset) on a tiny plan; the
check is always the same: the result equals one uninterrupted run of the same arguments. A resumed or retried
run is compared file for file, byte for byte (`assert_same_files`; only the worker count in
meta/rtcn_collection.json and the key order of meta/stats.json differ, by design); merged shards, joined by another path, by what a reader decodes
(`assert_same_dataset`: tables, video frames, stats, episodes, record).
"""

import contextlib
import importlib
import io
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import av
import numpy as np
import pandas as pd
import psutil
import pyarrow.parquet as pq
import pytest

from rtcn.cli.main import main
from rtcn.collect.recorder import FAULT_ENV, Recorder
from rtcn.collect.run import collect_dataset
from rtcn.configs.collect import PARTS_DIR, CollectConfig
from rtcn.data.locate import COLLECTION_PATH, is_dataset, locate_dataset
from rtcn.data.merge import MERGING_DIR, differing_setting
from rtcn.data.validate import validate_dataset
from rtcn.errors import RtcnError

ROBOTS = ["Panda", "IIWA"]
PLAN = ["--robots", *ROBOTS, "--episodes", "2", "--frames", "4", "--image-size", "32", "--cameras", "front"]
PLAN += ["--repo-id", "local/faults", "--seed", "3"]
# One process unless a test passes its own --workers after PLAN (argparse keeps the last): the unset count (one per
# core) would add worker start-ups to a suite that already keeps both cores busy.
PLAN += ["--workers", "1"]
N_EPISODES = 4
# A run takes 20-60 s on 2 idle cores; generous, because `nice -n 19` beside a training job gets little CPU.
TIMEOUT_S = 1800


def _sigint_as_in_a_terminal() -> None:
    """A shell starts background jobs (`nohup make test &`) with SIGINT ignored, and the child would inherit
    that; a user's Ctrl-C reaches a foreground run, so the run under test gets the default handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def rtcn(*args: str, env: dict[str, str] | None = None, **popen) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "rtcn.cli.main", *args],
        env=os.environ | {"OMP_NUM_THREADS": "1"} | (env or {}),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_sigint_as_in_a_terminal,
        **popen,
    )


def collect(root: Path, *extra: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """`rtcn collect` through the CLI's own entry point, in this process: the runs that are not killed need no
    process of their own, and each saves a fresh interpreter's imports (seconds apiece)."""
    argv = ["collect", "--root", str(root), *PLAN, *extra]
    stderr = io.StringIO()
    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stderr(stderr):
        for name, value in (env or {}).items():
            patch.setenv(name, value)
        returncode = main(argv)
    return subprocess.CompletedProcess(argv, returncode, "", stderr.getvalue())


def finish(proc: subprocess.Popen, timeout: float = TIMEOUT_S) -> subprocess.CompletedProcess:
    """Wait for `proc`; on a timeout kill it (and its workers) so that no collection outlives the test."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        for child in psutil.Process(proc.pid).children(recursive=True):
            child.kill()
        proc.kill()
        raise
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def contents(root: Path) -> dict:
    """Everything a user reads from a dataset: the frame table, decoded video frames, stats, episodes, record."""
    data = pd.concat([pq.read_table(f).to_pandas() for f in sorted((root / "data").rglob("*.parquet"))])
    videos = {}
    for key_dir in sorted((root / "videos").iterdir()):
        frames = []
        for f in sorted(key_dir.rglob("*.mp4")):
            with av.open(str(f)) as c:
                frames += [fr.to_ndarray(format="rgb24") for fr in c.decode(video=0)]
        videos[key_dir.name] = np.stack(frames)
    episodes = pd.concat([pq.read_table(f).to_pandas() for f in sorted((root / "meta/episodes").rglob("*.parquet"))])
    collection = json.loads((root / COLLECTION_PATH).read_text())
    for key in ("workers", "rtcn_version"):
        collection.pop(key)
    return {
        "data": {c: np.stack(data[c].to_numpy()) for c in data.columns},
        "videos": videos,
        "stats": json.loads((root / "meta/stats.json").read_text()),
        "lengths": episodes["length"].tolist(),
        "tasks": [list(t) for t in episodes["tasks"]],
        "collection": collection,
    }


def assert_same_dataset(root: Path, reference: Path) -> None:
    got, want = contents(root), contents(reference)
    assert got["lengths"] == want["lengths"] and got["tasks"] == want["tasks"]
    assert got["data"].keys() == want["data"].keys()
    for col in want["data"]:
        np.testing.assert_array_equal(got["data"][col], want["data"][col], err_msg=col)
    assert got["videos"].keys() == want["videos"].keys()
    for key in want["videos"]:
        np.testing.assert_array_equal(got["videos"][key], want["videos"][key], err_msg=key)
    for key, stats in want["stats"].items():
        for name, value in stats.items():
            np.testing.assert_allclose(got["stats"][key][name], value, rtol=1e-5, atol=1e-6, err_msg=f"{key} {name}")
    assert got["collection"] == want["collection"]


# The files of a resumed collection that differ from an uninterrupted run's by design, compared as JSON with
# these keys left out: the collection record names the worker count of the run that finished it, and
# meta/stats.json's keys come in an order that varies between runs (its values are equal, exactly). Every
# other file is byte for byte the same.
DIFFERS_BY_DESIGN = {COLLECTION_PATH: {"workers"}, "meta/stats.json": set()}


def assert_same_files(root: Path, reference: Path) -> None:
    """The resumed dataset is the uninterrupted one file for file: the same names and the same bytes (the
    parquet tables, the mp4 files, info.json, ...), apart from DIFFERS_BY_DESIGN."""
    names = {str(p.relative_to(reference)) for p in reference.rglob("*") if p.is_file()}
    assert {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()} == names
    for name in sorted(names):
        got, want = (root / name).read_bytes(), (reference / name).read_bytes()
        if name in DIFFERS_BY_DESIGN:
            got_json, want_json = json.loads(got), json.loads(want)
            for key in DIFFERS_BY_DESIGN[name]:
                got_json.pop(key), want_json.pop(key)
            assert got_json == want_json, name
        else:
            assert got == want, f"{name} differs from the uninterrupted run's"


# The one line LeRobot's torchcodec check leaves (rtcn._torchcodec_once) where torchcodec cannot load: on a
# machine without FFmpeg 5's libraries, which `make` installs only where it can (.ci/system_packages.sh).
TORCHCODEC_FALLBACK = (
    "WARNING:lerobot.utils.import_utils:torchcodec cannot load here (no FFmpeg libraries it supports); "
    "video decodes with PyAV\n"
)


def torchcodec_loads() -> bool:
    """Whether torchcodec loads here, checked the way LeRobot does (after PyAV, as rtcn imports it)."""
    try:
        importlib.import_module("torchcodec")
    except (ImportError, OSError, RuntimeError):
        return False
    return True


def assert_one_progress_bar(run: subprocess.CompletedProcess, episodes: int, torchcodec: bool) -> None:
    """What a user's screen shows: the recording bar, then the join's, and nothing else (no `Map:` bars from
    `datasets`, no LeRobot aggregate bar, no traceback), except, where torchcodec cannot load, its fallback once,
    as one line."""
    assert run.returncode == 0, run.stderr
    assert run.stderr.count(TORCHCODEC_FALLBACK) == (0 if torchcodec else 1), run.stderr
    rest = run.stderr.replace(TORCHCODEC_FALLBACK, "")
    for noise in ("Map", "Copy data", "Traceback", "torchcodec", "WARNING"):
        assert noise not in rest, run.stderr
    # tqdm writes the rate as frame/s, or s/frame when a loaded machine runs below one frame a second.
    assert "collect: 100%" in rest and re.search(rf"(frame/s|s/frame), {episodes}/{episodes} episodes\]", rest)
    # The join of the parts: one bar counting them, then the validation of the joined dataset.
    assert re.search(rf"join: 100%.*\| {episodes}/{episodes} \[.*validated\]", rest), rest


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("faults") / "reference"
    run = finish(rtcn("collect", "--root", str(root), *PLAN))  # a process of its own: what a user's screen shows
    assert_one_progress_bar(run, N_EPISODES, torchcodec=torchcodec_loads())
    return root


# Run by Python at start-up from PYTHONPATH: torchcodec's libraries fail to load as they do where FFmpeg is
# missing (torch loads them with ctypes.CDLL; the error is the dynamic loader's).
NO_FFMPEG_SITECUSTOMIZE = """
import ctypes


class _CDLL(ctypes.CDLL):
    def __init__(self, name, *args, **kwargs):
        if "libtorchcodec" in str(name):
            raise OSError(f"{name}: libavutil.so.57: cannot open shared object file: No such file or directory")
        super().__init__(name, *args, **kwargs)


ctypes.CDLL = _CDLL
"""


def test_torchcodec_that_cannot_load_is_one_line(tmp_path):
    """With or without FFmpeg's libraries on this machine, a run where torchcodec cannot load shows the
    fallback as its one documented line."""
    (tmp_path / "sitecustomize.py").write_text(NO_FFMPEG_SITECUSTOMIZE)
    pythonpath = os.pathsep.join(filter(None, [str(tmp_path), os.environ.get("PYTHONPATH")]))
    plan = ["--robots", "Panda", "--episodes", "1", "--frames", "2", "--image-size", "32", "--cameras", "front"]
    plan += ["--repo-id", "local/no_ffmpeg"]
    run = finish(rtcn("collect", "--root", str(tmp_path / "ds"), *plan, env={"PYTHONPATH": pythonpath}))
    assert_one_progress_bar(run, 1, torchcodec=False)


def finished_parts(root: Path) -> list[str]:
    return sorted(p.name for p in (root / PARTS_DIR).glob("ep_*"))


def wait_for_parts(root: Path, proc: subprocess.Popen, n: int) -> None:
    deadline = time.time() + TIMEOUT_S
    while len(finished_parts(root)) < n if (root / PARTS_DIR).is_dir() else True:
        assert proc.poll() is None, proc.communicate()[1]
        assert time.time() < deadline, "collection made no progress"
        time.sleep(0.05)


def wait_for_path(path: Path, proc: subprocess.Popen) -> None:
    deadline = time.time() + TIMEOUT_S
    while not path.exists():
        assert proc.poll() is None, proc.communicate()[1]
        assert time.time() < deadline, f"the collection never reached {path.name}"
        time.sleep(0.01)


def assert_unfinished(root: Path) -> None:
    """Not a dataset to LeRobot's layout check, nor to any rtcn command that reads one."""
    assert not is_dataset(root)
    with pytest.raises(RtcnError, match="unfinished collection"):
        locate_dataset(root)
    assert not validate_dataset(root).ok


# Each signal and each worker count at least once. A SIGKILL of the one-process run leaves what a SIGKILL of the
# two-worker one does (finished parts, each renamed into place whole: the rename test below), so it is not run.
@pytest.mark.parametrize(
    "sig, workers, seed, stage",
    [
        (signal.SIGINT, 1, 0, "episodes"),
        (signal.SIGKILL, 2, 2, "episodes"),
        (signal.SIGTERM, 2, 3, "episodes"),
        (signal.SIGKILL, 2, 4, "aggregate"),
    ],
    ids=["sigint-1worker", "sigkill-2workers", "sigterm-2workers", "sigkill-in-aggregate"],
)
def test_kill_then_resume_equals_an_uninterrupted_run(tmp_path, reference, sig, workers, seed, stage):
    """Kill points spread over the run: while episodes are recorded (after a random number of them, at a
    random moment of the next), and inside the final join of the parts (`aggregate_into`: LeRobot's
    aggregate into ROOT/.merging, its validation, the moves into ROOT)."""
    rng = random.Random(seed)
    root = tmp_path / "ds"
    proc = rtcn("collect", "--root", str(root), *PLAN, "--workers", str(workers))
    if stage == "episodes":
        # At least two episodes still to record when the signal comes, so a fast machine cannot finish them
        # inside the pause (a Ctrl-C after the last episode rightly completes the dataset and exits 0).
        wait_for_parts(root, proc, rng.randint(1, N_EPISODES - 2))
        time.sleep(rng.uniform(0, 0.2))  # somewhere inside the next episode(s)
    else:
        wait_for_path(root / MERGING_DIR, proc)
        time.sleep(rng.uniform(0, 0.3))  # somewhere inside the join (on 2 idle cores it takes seconds)
    children = psutil.Process(proc.pid).children(recursive=True)
    assert proc.poll() is None, "the run finished before it could be interrupted"
    proc.send_signal(sig)
    err = finish(proc).stderr
    assert proc.returncode != 0, f"the signal came after every episode had finished: {err[-300:]}"
    if sig != signal.SIGKILL:
        assert "--resume" in err  # the way on is printed
    psutil.wait_procs(children, timeout=20)  # no worker outlives the run, even after SIGKILL
    assert not any(c.is_running() and c.status() != psutil.STATUS_ZOMBIE for c in children)
    with pytest.raises(RtcnError, match="unfinished collection"):
        locate_dataset(root)  # even when the join had moved meta/ into ROOT: the plan is still there
    if stage == "episodes":
        assert_unfinished(root)
    kept = finished_parts(root)
    assert 1 <= len(kept) < N_EPISODES if stage == "episodes" else len(kept) == N_EPISODES
    # Finished episodes are kept, not recorded again: recording any of them on resume would fail.
    faults = ",".join(f"{name.split('_')[1]}:{int(name.split('_')[2])}:2" for name in kept)
    resumed = collect(root, "--resume", "--workers", str(3 - workers), env={FAULT_ENV: faults})
    assert resumed.returncode == 0, resumed.stderr
    assert not (root / PARTS_DIR).exists() and not (root / MERGING_DIR).exists()
    assert_same_files(root, reference)


def test_failing_episode_is_retried_once_then_the_run_stops_resumably(tmp_path, reference):
    root = tmp_path / "ds"
    once = collect(root, env={FAULT_ENV: "IIWA:0:1"})
    assert once.returncode == 0, once.stderr
    assert "IIWA episode 0 failed (RuntimeError: fault injected" in once.stderr and "retrying it once" in once.stderr
    assert_same_dataset(root, reference)

    root = tmp_path / "ds2"
    twice = collect(root, env={FAULT_ENV: "IIWA:0:2"})
    assert twice.returncode == 2
    last = twice.stderr.strip().splitlines()[-1]
    assert last.startswith("rtcn collect: error: IIWA episode 0 failed twice (RuntimeError: fault injected")
    assert "run the same command with --resume" in last
    assert_unfinished(root)
    assert finished_parts(root) == ["ep_Panda_00000", "ep_Panda_00001"]

    changed = collect(root, "--resume", "--frames", "5")
    assert changed.returncode == 2
    assert changed.stderr.strip() == (
        "rtcn collect: error: --resume with different settings: --frames was 4, now 5; repeat the original arguments"
    )
    assert finished_parts(root) == ["ep_Panda_00000", "ep_Panda_00001"]
    resumed = collect(root, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert_same_files(root, reference)
    again = collect(root, "--resume")
    assert again.returncode == 0 and "already complete" in again.stderr


def test_failed_write_is_retried_and_the_next_episode_renders_meanwhile(tmp_path, reference, monkeypatch, capsys):
    """One worker writes each episode on a thread while the next renders; a write that fails is redone."""
    write, calls = Recorder._write, []

    def flaky_write(self, rows, tmp):
        calls.append((tmp.name, threading.current_thread().name))
        if len(calls) == 2:
            raise OSError("disk full (injected)")
        write(self, rows, tmp)

    monkeypatch.setattr(Recorder, "_write", flaky_write)
    config = CollectConfig(
        root=tmp_path / "ds",
        repo_id="local/faults",
        robots=ROBOTS,
        episodes=2,
        frames=4,
        image_size=32,
        cameras=["front"],
        seed=3,
        workers=1,
    )
    collect_dataset(config, show_progress=False)
    assert "Panda episode 1 failed (OSError: disk full (injected)); retrying it once" in capsys.readouterr().err
    assert [name.split("_" + str(os.getpid()))[0] for name, _ in calls] == [
        "tmp_ep_Panda_00000",
        "tmp_ep_Panda_00001",
        "tmp_ep_IIWA_00000",  # rendered while Panda's episode 1 was being written (and failing)
        "tmp_ep_Panda_00001",
        "tmp_ep_IIWA_00001",
    ]
    assert all(thread.startswith("rtcn-writer") for _, thread in calls)
    assert_same_dataset(config.root, reference)


def test_worker_killed_mid_episode_is_replaced_and_its_episode_retried(tmp_path, reference):
    root = tmp_path / "ds"
    proc = rtcn("collect", "--root", str(root), *PLAN, "--workers", "2")
    deadline = time.time() + TIMEOUT_S
    while not list((root / PARTS_DIR).glob("tmp_*")) if (root / PARTS_DIR).is_dir() else True:
        assert proc.poll() is None and time.time() < deadline
        time.sleep(0.05)
    victim_pid = int(next((root / PARTS_DIR).glob("tmp_*")).name.rsplit("_", 1)[1])
    os.kill(victim_pid, signal.SIGKILL)  # as a segfault in the simulator or renderer would
    err = finish(proc).stderr
    assert proc.returncode == 0, err
    assert "failed (worker process exited with -9); retrying it once" in err
    assert_same_dataset(root, reference)


def test_every_finished_part_and_the_final_dataset_are_on_disk_before_their_rename(tmp_path, monkeypatch):
    """What makes "power cut" true (docs/collection.md): a rename can reach the disk before the renamed
    files' data, so every file and folder of a finished episode part is fsynced before the part gets its
    name, the parts folder after it; the joined dataset likewise before and after it moves into ROOT; and
    the plan, whose absence marks a complete collection, is removed only after that. The fsync and rename
    calls are recorded in order from a real one-worker collection (its writer thread is in this process)."""
    events: list[tuple[str, str, str]] = []
    fsync, replace, unlink = os.fsync, os.replace, Path.unlink

    def record_fsync(fd):
        events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}"), ""))
        fsync(fd)

    def record_replace(src, dst):
        events.append(("rename", str(Path(src).resolve()), str(Path(dst).resolve())))
        replace(src, dst)

    def record_unlink(path, *args, **kwargs):
        events.append(("unlink", str(Path(path).resolve()), ""))
        unlink(path, *args, **kwargs)

    monkeypatch.setattr(os, "fsync", record_fsync)
    monkeypatch.setattr(os, "replace", record_replace)
    monkeypatch.setattr(Path, "unlink", record_unlink)
    root = (tmp_path / "ds").resolve()
    assert collect(root, "--workers", "1").returncode == 0
    parts = root / PARTS_DIR

    def synced_before(i: int, tree: str) -> set[str]:
        return {
            path for kind, path, _ in events[:i] if kind == "fsync" and (path == tree or path.startswith(tree + "/"))
        }

    renames = [(i, src, dst) for i, (kind, src, dst) in enumerate(events) if kind == "rename"]
    episode_renames = [(i, src, dst) for i, src, dst in renames if Path(dst).parent == parts and "/ep_" in dst]
    assert len(episode_renames) == N_EPISODES
    for i, src, _ in episode_renames:
        synced = synced_before(i, src)
        assert src in synced, f"{src} itself was not fsynced before its rename"
        assert any(path.endswith("/meta/info.json") for path in synced), synced
        assert any(path.endswith(".mp4") for path in synced) and any(path.endswith(".parquet") for path in synced)
        assert ("fsync", str(parts), "") in events[i + 1 :], "the parts folder was not fsynced after the rename"
    moves = [(i, src, dst) for i, src, dst in renames if Path(dst).parent == root]
    assert [Path(dst).name for _, _, dst in moves] == ["data", "videos", "meta"]
    first_move, last_move = moves[0][0], moves[-1][0]
    staged = synced_before(first_move, str(Path(moves[0][1]).parent))
    for path in (p for p in root.rglob("*") if p.is_file() and PARTS_DIR not in p.parts):
        staged_name = str(Path(moves[0][1]).parent / path.relative_to(root))
        assert staged_name in staged, f"{path.relative_to(root)} was moved into place before it was on disk"
    plan_removed = events.index(("unlink", str(parts / "plan.json"), ""))
    assert ("fsync", str(root), "") in events[last_move + 1 : plan_removed], "ROOT not fsynced before the plan went"
    assert is_dataset(root) and not parts.exists()


def test_shards_merge_into_the_one_machine_dataset(tmp_path, reference):
    shards = [tmp_path / f"shard{i}" for i in range(2)]
    for i, root in enumerate(shards):
        run = collect(root, "--shard", str(i), "--num-shards", "2")
        assert run.returncode == 0, run.stderr
        assert validate_dataset(root).ok
    missing = rtcn("merge", "--roots", str(shards[1]), str(shards[1]), "--out", str(tmp_path / "bad"))
    refused = finish(missing)
    assert refused.returncode == 2 and "shard 1 is given twice" in refused.stderr
    merge = rtcn("merge", "--roots", str(shards[1]), str(shards[0]), "--out", str(tmp_path / "merged"))
    merged = finish(merge)
    assert merged.returncode == 0, merged.stderr
    assert ": OK" in merged.stdout
    assert_same_dataset(tmp_path / "merged", reference)


def test_a_setting_one_collection_did_not_record_is_named_so():
    """A shard or resume of a collection recorded before a setting existed (e.g. --mesh-detail) says so."""
    old, new = {"fps": 20}, {"fps": 20, "mesh_detail": "simplified"}
    expected = "--mesh-detail was not recorded (collected before rtcn recorded it), now 'simplified'"
    assert differing_setting(old, new) == expected
    assert differing_setting(new, {"fps": 20, "mesh_detail": "full"}) == "--mesh-detail was 'simplified', now 'full'"
    assert differing_setting(new, dict(new)) is None


def test_bad_shard_flags(tmp_path):
    for extra, message in [
        (["--shard", "2", "--num-shards", "2"], "--shard must be in 0..1 for --num-shards 2"),
        (["--num-shards", "0"], "--num-shards must be positive, got 0"),
        (["--num-shards", "5"], "--num-shards 5 is more than the 4 episodes of the plan"),
    ]:
        run = collect(tmp_path / "ds", *extra)
        assert run.returncode == 2 and message in run.stderr and len(run.stderr.strip().splitlines()) == 1
        assert not (tmp_path / "ds").exists()


def test_resume_refusals(tmp_path):
    nothing = collect(tmp_path / "empty", "--resume")
    assert nothing.returncode == 2 and "holds no rtcn collection to continue" in nothing.stderr
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "file").write_text("x")
    assert "holds no rtcn collection" in collect(tmp_path / "other", "--resume").stderr
    assert (tmp_path / "other" / "file").read_text() == "x"


# -- rtcn validate catches each corruption --------------------------------------------------------------------


def _rewrite_data(root: Path, change) -> None:
    path = next((root / "data").rglob("*.parquet"))
    df = pq.read_table(path).to_pandas()
    change(df)
    df.to_parquet(path)


def _set_info(root: Path, **changes) -> None:
    path = root / "meta/info.json"
    info = json.loads(path.read_text())
    for key, value in changes.items():
        if key == "image_shape":
            info["features"]["observation.images.front"]["shape"] = value
        else:
            info[key] = value
    path.write_text(json.dumps(info))


def _nan_action(df):
    df.at[2, "action"] = np.array([np.nan, 0, 1, 1], dtype=np.float32)


def _far_action(df):
    df.at[1, "action"] = np.array([2.0, 0, 1, 1], dtype=np.float32)


def _wrong_robot(df):
    df.at[0, "observation.robot_index"] = np.array([3])


CORRUPTIONS = {
    "truncated parquet": (
        lambda r: (p := next((r / "data").rglob("*.parquet"))).write_bytes(p.read_bytes()[:-100]),
        "cannot be read (truncated or corrupt",
    ),
    "deleted video": (lambda r: next((r / "videos").rglob("*.mp4")).unlink(), "file-000.mp4 is missing"),
    "video cut to its header": (
        lambda r: (p := next((r / "videos").rglob("*.mp4"))).write_bytes(p.read_bytes()[:300]),
        "file-000.mp4 holds no video stream",
    ),
    "video cut in half": (
        lambda r: (p := next((r / "videos").rglob("*.mp4"))).write_bytes(p.read_bytes()[: p.stat().st_size // 2]),
        "file-000.mp4 does not decode (",
    ),
    "info.json not JSON": (lambda r: (r / "meta/info.json").write_text("{"), "meta/info.json is not valid JSON"),
    "info.json frame count": (lambda r: _set_info(r, total_frames=99), "says 99 frames, the episodes add up to 16"),
    "info.json episode count": (lambda r: _set_info(r, total_episodes=5), "says 5 episodes"),
    "info.json image shape": (
        lambda r: _set_info(r, image_shape=[64, 64, 3]),
        "frames are 32x32, the feature says 64x64",
    ),
    "NaN": (lambda r: _rewrite_data(r, _nan_action), "episode 0 (data/chunk-000/file-000.parquet): action holds NaN"),
    "action outside the box": (lambda r: _rewrite_data(r, _far_action), "1 action(s) outside the workspace box"),
    "two robots in one episode": (lambda r: _rewrite_data(r, _wrong_robot), "takes values [0, 3], want one robot"),
    "deleted episode metadata": (lambda r: shutil.rmtree(r / "meta/episodes"), "holds no episode metadata"),
}


def test_validate_passes_a_collected_dataset(reference):
    run = rtcn("validate", "--root", str(reference))
    out = finish(run).stdout
    assert run.returncode == 0
    assert out.strip() == f"{reference}: 4 episodes, 16 frames, 1 video files decoded: OK"


@pytest.mark.parametrize("name", list(CORRUPTIONS))
def test_validate_catches(tmp_path, reference, name):
    corrupt, expected = CORRUPTIONS[name]
    root = tmp_path / "ds"
    shutil.copytree(reference, root)
    corrupt(root)
    report = validate_dataset(root)
    assert not report.ok
    assert any(expected in p for p in report.problems), report.problems


def test_push_validates_before_uploading(hub, tmp_path, reference):
    from rtcn.hub.push import PushConfig, push_dataset

    root = tmp_path / "ds"
    shutil.copytree(reference, root)
    _rewrite_data(root, _nan_action)
    with pytest.raises(RtcnError, match="failed validation, nothing was uploaded: episode 0 .*action holds NaN"):
        push_dataset(PushConfig(root=root, repo_id="alice/faults"))
    assert hub.calls == []
