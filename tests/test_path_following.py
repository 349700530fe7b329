"""No episode whose arm did not follow its path: the collector draws it again, `rtcn validate` finds it.

The arm that cannot follow is made so for real in the simulator: RTCN_COLLECT_LOCKED_JOINT locks its joints (a
damping no torque overcomes) for the draws it names. The doctored datasets are real collections whose recorded
paths are then changed the way a failed episode looks (a jump, an arm sinking through the table, an action the
arm did not follow), their camera labels reprojected, so that the followed-path check is the only one to fail.
"""

import contextlib
import io
import json
import re
import shlex
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from test_collect_faults import assert_same_files
from test_lerobot_edit_dataset import edit

from rtcn.cli.main import main
from rtcn.collect.recorder import FAULT_ENV, LOCKED_JOINT_ENV, MAX_DRAWS, camera_labels
from rtcn.configs.hub import CardConfig
from rtcn.data.features import ACTION, EEF_POS, EXTRINSICS, INTRINSICS, JOINT_LABEL_NAMES, camera_label_key
from rtcn.data.layout import COLLECTION_PATH
from rtcn.data.validate import validate_dataset
from rtcn.hub.dataset_card import write_dataset_card
from rtcn.path_following import SETTLE_S, bounds, path_fault

FPS, FRAMES, SIZE = 10, 16, 32  # the tracking check starts after SETTLE_S: frame 10 at 10 fps
SETTLE = round(SETTLE_S * FPS)
PLAN = ["--robots", "Panda", "--episodes", "3", "--frames", str(FRAMES), "--fps", str(FPS)]
PLAN += ["--image-size", str(SIZE), "--cameras", "front", "--repo-id", "local/followed", "--seed", "5"]
DATA = "data/chunk-000/file-000.parquet"


def collect(root: Path, *extra: str, env: dict[str, str] | None = None) -> tuple[int, str]:
    """(exit code, screen) of `rtcn collect` through the CLI's entry point, in this process."""
    stderr = io.StringIO()
    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stderr(stderr):
        for name, value in (env or {}).items():
            patch.setenv(name, value)
        code = main(["collect", "--root", str(root), *PLAN, "--workers", "1", *extra])
    return code, stderr.getvalue()


def episode_rows(root: Path, episode: int) -> pd.DataFrame:
    data = pq.read_table(root / DATA).to_pandas()
    return data[data["episode_index"] == episode].drop(columns=["index", "episode_index"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def plain(tmp_path_factory) -> Path:
    """Panda x 3 episodes, every arm free: the collection the redrawn runs are compared with."""
    root = tmp_path_factory.mktemp("followed") / "plain"
    code, screen = collect(root)
    assert code == 0, screen
    return root


@pytest.fixture(scope="module")
def redrawn(tmp_path_factory) -> tuple[Path, str]:
    """The same plan, episode 1's arm locked in its first draw: (root, what the screen showed)."""
    root = tmp_path_factory.mktemp("followed") / "redrawn"
    code, screen = collect(root, env={LOCKED_JOINT_ENV: "Panda:1:1"})
    assert code == 0, screen
    return root, screen


def test_path_fault_names_the_first_bound_broken():
    t = np.linspace(0.0, 1.0, FRAMES)[:, None]
    targets = np.array([-0.1, 0.0, 1.0]) + t * np.array([0.1, 0.1, 0.1])
    assert path_fault(targets, targets, FPS) is None
    late = targets.copy()
    late[SETTLE - 2 :] += [0.0, 0.0, 0.04]  # 4 cm off from before the check starts: under its bound
    assert path_fault(late, targets, FPS) is None
    far = targets.copy()
    far[:, 1] += np.clip(np.arange(FRAMES) - (SETTLE - 5), 0, 4) * 0.03  # 12 cm off from before SETTLE, 3 cm a frame
    fault = path_fault(far, targets, FPS)
    assert (fault.check, fault.frame, round(fault.value_m, 3)) == ("tracking", SETTLE, 0.12)
    jump = targets.copy()
    jump[4] += [0.0, 0.0, 1.1 * bounds(FPS)["jump"]]
    assert (path_fault(jump, targets, FPS).check, path_fault(jump, targets, FPS).frame) == ("jump", 4)
    sinking = targets.copy()
    sinking[:, 2] -= 0.06 * np.arange(FRAMES)  # 6 cm a frame: no jump, through the table within a second
    fault = path_fault(sinking, targets, FPS)
    assert fault.check == "workspace" and fault.frame < SETTLE
    assert "outside the workspace box at frame" in fault.describe()


def test_an_arm_that_cannot_follow_is_drawn_again_and_the_others_are_unchanged(plain, redrawn):
    root, screen = redrawn
    record = json.loads((root / COLLECTION_PATH).read_text())
    episodes = record["episode_tracking_cm"]
    assert [e["draws"] for e in episodes] == [1, 2, 1]
    (rejected,) = episodes[1]["rejected"]
    assert rejected["check"] == "tracking" and rejected["frame"] >= SETTLE and rejected["value_cm"] > 8
    assert record["redrawn"] == {"Panda": {"episodes": 3, "redrawn_episodes": 1, "rejected_draws": {"tracking": 1}}}
    assert record["path_following"]["max_draws"] == MAX_DRAWS
    # The episodes whose arm followed at once are those of a collection without the lock, frame for frame.
    for episode in (0, 2):
        pd.testing.assert_frame_equal(episode_rows(root, episode), episode_rows(plain, episode))
    assert not episode_rows(root, 1)[ACTION].equals(episode_rows(plain, 1)[ACTION])  # a new path
    assert validate_dataset(root).ok and validate_dataset(plain).ok
    # The screen: the recording bar counting the redraw, then the join's bar.
    assert re.search(r"collect: 100%.*3/3 episodes, 1 redrawn\]", screen), screen
    assert re.search(r"join: 100%.*3/3 .*validated\]", screen), screen
    card = write_dataset_card(root, CardConfig(repo_id="local/followed"), root.parent / "card.md").read_text()
    assert "| Followed paths | every episode's arm within 8 cm of its commanded position" in card
    assert "Panda 1 of 3 (tracking 1 rejected draws)" in card


def test_two_workers_and_a_resume_give_the_one_worker_dataset(redrawn, tmp_path):
    lock = {LOCKED_JOINT_ENV: "Panda:1:1"}
    code, screen = collect(tmp_path / "two", "--workers", "2", env=lock)
    assert code == 0, screen
    assert_same_files(tmp_path / "two", redrawn[0])
    # Episode 2 fails twice after episode 1 was redrawn and written: the run stops; the resume keeps that part.
    code, screen = collect(tmp_path / "resumed", env=lock | {FAULT_ENV: "Panda:2:2"})
    assert code == 2 and "failed twice" in screen, screen
    code, screen = collect(tmp_path / "resumed", "--resume", env=lock)
    assert code == 0, screen
    assert_same_files(tmp_path / "resumed", redrawn[0])


def test_an_arm_that_follows_no_draw_stops_the_run_with_one_line(tmp_path):
    # 3 s a draw: every one of the draws' paths leaves the locked arm's reach (the first 1.6 s of a few do not).
    code, screen = collect(tmp_path / "stuck", "--frames", "30", env={LOCKED_JOINT_ENV: f"Panda:0:{MAX_DRAWS}"})
    assert code == 2
    assert "Traceback" not in screen
    last = screen.strip().splitlines()[-1]
    assert re.fullmatch(
        rf"rtcn collect: error: Panda episode 0: the arm did not follow its path in {MAX_DRAWS} draws \(the last broke "
        r"tracking: "
        r"\d+\.\d cm from its commanded position at frame \d+ \(bound 8 cm after the first 1 s\)\); leave Panda "
        r"out of --robots or collect with another --seed",
        last,
    ), last


def _relabel(df: pd.DataFrame, row: int, eef: np.ndarray) -> None:
    """Put the end-effector of `row` at `eef` with its camera labels as the collector would have written them."""
    intrinsics = np.array(df.at[row, camera_label_key("front", INTRINSICS)], dtype=np.float64)
    extrinsics = np.array(df.at[row, camera_label_key("front", EXTRINSICS)], dtype=np.float64)
    df.at[row, EEF_POS] = eef.astype(np.float32)
    for key, value in camera_labels(eef, {"front": (intrinsics, extrinsics)}, SIZE, np.zeros((0, 3))).items():
        if key in df.columns and not key.endswith(tuple(JOINT_LABEL_NAMES)):  # the joints stay where they were
            df.at[row, key] = value


def _doctor(root: Path) -> None:
    """Episode 0: a jump of 20 cm at frame 5; episode 1: the arm sinks through the table, 6 cm a frame; episode
    2: every action 12 cm off the path the arm took. Episode 3 is left as collected."""
    df = pq.read_table(root / DATA).to_pandas()
    rows = {ep: df.index[df["episode_index"] == ep] for ep in range(3)}
    jump = rows[0][5]
    _relabel(df, jump, np.array(df.at[jump, EEF_POS], dtype=np.float64) + [0.0, 0.0, 0.2])
    for t, row in enumerate(rows[1]):
        _relabel(df, row, np.array(df.at[row, EEF_POS], dtype=np.float64) - [0.0, 0.0, 0.06 * t])
    for row in rows[2]:
        df.at[row, ACTION] = (np.array(df.at[row, ACTION]) + [0.0, 0.12, 0.0, 0.0]).astype(np.float32)
    df.to_parquet(root / DATA)


@pytest.fixture(scope="module")
def doctored(tmp_path_factory) -> Path:
    """Panda x 4 episodes, three of them doctored (`_doctor`): a dataset from before the collector checked."""
    root = tmp_path_factory.mktemp("followed") / "doctored"
    code, screen = collect(root, "--episodes", "4")
    assert code == 0, screen
    assert validate_dataset(root).ok
    _doctor(root)
    return root


def test_validate_names_each_episode_that_did_not_follow(doctored, capsys):
    report = validate_dataset(doctored)
    assert report.unfollowed == [0, 1, 2] and report.only_unfollowed, report.problems
    jump, sinking, off = report.problems
    assert "episode 0" in jump and re.search(
        r"did not follow its path \(jump\): a jump of \d+\.\d cm in one frame at frame 5 ", jump
    )
    assert "episode 1" in sinking and "(workspace)" in sinking and "outside the workspace box" in sinking
    assert "episode 2" in off and "(tracking): 1" in off and f"at frame {SETTLE} " in off
    assert main(["validate", "--root", str(doctored)]) == 1
    out, err = capsys.readouterr()
    assert sum("did not follow its path" in line for line in out.splitlines()) == 3
    (line,) = err.strip().splitlines()
    assert line.startswith(
        f"rtcn validate: error: 3 episode(s) of {doctored} did not follow their paths (episodes 0,1,2)"
    )


def test_the_advice_drops_them_with_lerobot_edit_dataset(doctored, capsys):
    """The command `rtcn validate` prints, run as printed: LeRobot's editor deletes the episodes, and the rest
    validates."""
    main(["validate", "--root", str(doctored)])
    line = capsys.readouterr().err
    command = shlex.split(re.search(r"`(lerobot-edit-dataset [^`]+)`", line)[1])
    assert command[0] == "lerobot-edit-dataset"
    edit(*command[1:])
    checked = Path(f"{doctored}_checked")
    report = validate_dataset(checked)
    assert report.ok and report.episodes == 1, report.problems
    shutil.rmtree(checked)
