"""`rtcn validate` trips on each thing it checks: one real tiny collection, copied and damaged one way per
case, then validated (tests/test_collect_faults.py::test_validate_catches holds the file-level damage:
truncated and deleted files, NaN, actions outside the box, two robots in one episode)."""

import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from conftest import collect_tiny

from rtcn.cli.main import main
from rtcn.data.features import (
    CAMERA_KEY_PREFIX,
    EEF_IN_VIEW,
    EEF_PIXEL,
    EXTRINSICS,
    JOINT_IN_VIEW,
    JOINT_LABEL_NAMES,
    camera_label_key,
)
from rtcn.data.layout import COLLECTION_PATH, UNFINISHED_PATH
from rtcn.data.validate import validate_dataset
from rtcn.robots import ROBOTS

FRAMES = 4
VIDEO = "videos/observation.images.front/chunk-000/file-000.mp4"
DATA = "data/chunk-000/file-000.parquet"
EPISODES = "meta/episodes/chunk-000/file-000.parquet"


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """Panda x 2 episodes x 4 frames, one 32 px camera: a dataset validate passes."""
    _, root = collect_tiny(
        tmp_path_factory.mktemp("validate") / "ds",
        "local/validate",
        robots=["Panda"],
        episodes=2,
        frames=FRAMES,
        image_size=32,
        cameras=["front"],
    )
    assert validate_dataset(root).ok, validate_dataset(root).problems
    return root


def _info(change: Callable[[dict], None]) -> Callable[[Path], None]:
    def apply(root: Path) -> None:
        path = root / "meta/info.json"
        info = json.loads(path.read_text())
        change(info)
        path.write_text(json.dumps(info))

    return apply


def _parquet(rel: str, change: Callable[[pd.DataFrame], None]) -> Callable[[Path], None]:
    def apply(root: Path) -> None:
        df = pq.read_table(root / rel).to_pandas()
        change(df)
        df.to_parquet(root / rel)

    return apply


def _set_cell(column: str, row: int, value) -> Callable[[pd.DataFrame], None]:
    def change(df: pd.DataFrame) -> None:
        df.at[row, column] = value

    return change


def _state(row: int, joint: int, value: float) -> Callable[[pd.DataFrame], None]:
    def change(df: pd.DataFrame) -> None:
        state = np.array(df.at[row, "observation.state"], dtype=np.float32)
        state[joint] = value
        df.at[row, "observation.state"] = state

    return change


def _camera_label(row: int, label: str, column: int, delta: float) -> Callable[[pd.DataFrame], None]:
    def change(df: pd.DataFrame) -> None:
        key = camera_label_key("front", label)
        values = np.atleast_1d(np.array(df.at[row, key], dtype=np.float32))
        values[column] += delta
        df.at[row, key] = values

    return change


def _robot_of_first_episode(index: int) -> Callable[[pd.DataFrame], None]:
    def change(df: pd.DataFrame) -> None:
        for row in df.index[df["episode_index"] == 0]:
            df.at[row, "observation.robot_index"] = np.array([index])

    return change


def _shift_second_episode(df: pd.DataFrame) -> None:
    df.loc[df["episode_index"] == 1, ["dataset_from_index", "dataset_to_index"]] += 1


def _drop_last_frames(root: Path, n: int = 2) -> None:
    """Re-encode the camera's video without its last `n` frames: short, but a video that decodes."""
    path = root / VIDEO
    with av.open(str(path)) as source:
        stream = source.streams.video[0]
        frames = [frame.to_ndarray(format="rgb24") for frame in source.decode(stream)]
        fps = int(stream.average_rate)
    with av.open(str(path), "w") as out:
        video = out.add_stream("mpeg4", rate=fps)
        video.width, video.height, video.pix_fmt = frames[0].shape[1], frames[0].shape[0], "yuv420p"
        video.time_base = Fraction(1, fps)
        for pts, image in enumerate(frames[:-n]):
            frame = av.VideoFrame.from_ndarray(image, format="rgb24")
            frame.pts = pts
            out.mux(video.encode(frame))
        out.mux(video.encode())


def _unfinished(root: Path) -> None:
    (root / UNFINISHED_PATH).parent.mkdir()
    (root / UNFINISHED_PATH).write_text("{}")


def _rename_camera(info: dict) -> None:
    info["features"]["observation.images.side"] = info["features"].pop("observation.images.front")


# name -> (damage, a line the report must hold)
DAMAGE: dict[str, tuple[Callable[[Path], None], str]] = {
    "unfinished collection": (_unfinished, "an unfinished collection: complete it with `rtcn collect --resume`"),
    "info.json missing": (lambda r: (r / "meta/info.json").unlink(), "meta/info.json is missing"),
    "info.json lacks a key": (_info(lambda i: i.pop("fps")), "meta/info.json lacks 'fps'"),
    "codebase_version": (
        _info(lambda i: i.update(codebase_version="v2.1")),
        "meta/info.json: codebase_version v2.1 is not LeRobot v3",
    ),
    "no camera": (
        _info(lambda i: i["features"].pop("observation.images.front")),
        "meta/info.json has no observation.images.* video feature",
    ),
    "cameras not the recorded ones": (
        _info(_rename_camera),
        f"meta/info.json has the cameras side; {COLLECTION_PATH} records front",
    ),
    "collection record not JSON": (lambda r: (r / COLLECTION_PATH).write_text("{"), "is not valid JSON"),
    "video feature without files": (
        _info(_rename_camera),
        "meta/episodes/ gives no video file for observation.images.side, a video feature in meta/info.json",
    ),
    "feature missing": (
        _info(lambda i: i["features"].pop("observation.eef_quat")),
        "feature 'observation.eef_quat' is missing from meta/info.json",
    ),
    "wrong dtype": (
        _info(lambda i: i["features"]["observation.state"].update(dtype="float64")),
        "feature 'observation.state' is float64 [8], documented float32 [8]",
    ),
    "wrong shape": (
        _info(lambda i: i["features"]["observation.eef_pos"].update(shape=[2])),
        "feature 'observation.eef_pos' is float32 [2], documented float32 [3]",
    ),
    "data file missing": (lambda r: (r / DATA).unlink(), f"{DATA} is missing"),
    "episode metadata unreadable": (
        lambda r: (r / EPISODES).write_bytes((r / EPISODES).read_bytes()[:-100]),
        "episode metadata unreadable",
    ),
    "frame ranges not contiguous": (
        _parquet(EPISODES, _shift_second_episode),
        "meta/episodes/: episode frame ranges are not contiguous from 0",
    ),
    "episode short of rows": (
        _parquet(DATA, lambda df: df.drop(index=FRAMES + 1, inplace=True)),
        f"episode 1 ({DATA}): {FRAMES - 1} frames in the data, {FRAMES} in the metadata",
    ),
    "frame_index": (_parquet(DATA, _set_cell("frame_index", 1, 5)), f"frame_index is not 0..{FRAMES - 1}"),
    "Inf": (_parquet(DATA, _state(2, 0, np.inf)), f"episode 0 ({DATA}): observation.state holds NaN or Inf"),
    "robot index out of range": (
        _parquet(DATA, _robot_of_first_episode(len(ROBOTS))),
        f"observation.robot_index takes values [{len(ROBOTS)}], want one robot",
    ),
    "task names another robot": (
        _parquet(DATA, _robot_of_first_episode(1)),
        "robot Sawyer but its task names ['Panda']",
    ),
    "gripper out of range": (_parquet(DATA, _state(3, -1, 1.5)), "gripper state outside [0, 1]"),
    "pixel off its end-effector": (
        _parquet(DATA, _camera_label(2, EEF_PIXEL, 1, 0.5)),
        f"episode 0 ({DATA}): observation.cameras.front.eef_pixel is not where observation.eef_pos projects "
        "through the recorded camera at 1 frame(s), first at frame 2",
    ),
    "camera moved without its pixel": (
        _parquet(DATA, _camera_label(FRAMES, EXTRINSICS, 3, 0.01)),
        f"episode 1 ({DATA}): observation.cameras.front.eef_pixel is not where",
    ),
    "in-view flag wrong": (
        _parquet(DATA, _camera_label(1, EEF_IN_VIEW, 0, -1.0)),
        "observation.cameras.front.eef_in_view disagrees with observation.cameras.front.eef_pixel",
    ),
    "joint flag without its pixel": (
        _parquet(DATA, _camera_label(2, JOINT_IN_VIEW, 1, -1.0)),
        f"episode 0 ({DATA}): observation.cameras.front.joint_in_view disagrees with "
        "observation.cameras.front.joint_pixels and the image size at 1 frame(s), first at frame 2",
    ),
    "one camera label missing": (
        _info(lambda i: i["features"].pop("observation.cameras.front.intrinsics")),
        "feature 'observation.cameras.front.intrinsics' is missing from meta/info.json",
    ),
    "video short but decodable": (
        _drop_last_frames,
        f"episode 1, observation.images.front: {FRAMES - 2} video frames in {VIDEO}, want {FRAMES}",
    ),
}


@pytest.mark.parametrize("name", list(DAMAGE))
def test_validate_trips_on(tmp_path, reference, name):
    damage, expected = DAMAGE[name]
    root = tmp_path / "ds"
    shutil.copytree(reference, root)
    damage(root)
    report = validate_dataset(root)
    assert any(expected in problem for problem in report.problems), report.problems


@pytest.mark.parametrize("before", ["camera labels", "joint labels"])
def test_a_dataset_written_before_the_camera_or_joint_labels_still_validates(tmp_path, reference, before):
    root = tmp_path / "ds"
    shutil.copytree(reference, root)
    dropped = CAMERA_KEY_PREFIX if before == "camera labels" else tuple(JOINT_LABEL_NAMES)

    def gone(key: str) -> bool:
        return key.startswith(dropped) if before == "camera labels" else key.endswith(dropped)

    _info(lambda i: [i["features"].pop(k) for k in list(i["features"]) if gone(k)])(root)
    _parquet(DATA, lambda df: df.drop(columns=[c for c in df.columns if gone(c)], inplace=True))(root)
    report = validate_dataset(root)
    assert report.ok, report.problems
    assert not any(gone(key) for key in report.documented)
    assert (camera_label_key("front", EEF_PIXEL) in report.documented) == (before == "joint labels")


def test_short_video_still_decodes(tmp_path, reference):
    """The short-video case is a frame count, not a broken file: validate decodes it."""
    root = tmp_path / "ds"
    shutil.copytree(reference, root)
    _drop_last_frames(root)
    report = validate_dataset(root)
    assert report.videos == 1 and not any("does not decode" in p for p in report.problems)


def test_validate_command_exits_2_naming_the_first_problem(tmp_path, reference, capsys):
    root = tmp_path / "ds"
    shutil.copytree(reference, root)
    _parquet(DATA, _state(3, -1, 1.5))(root)
    assert main(["validate", "--root", str(root)]) == 2
    captured = capsys.readouterr()
    assert "1 problem(s)" in captured.out and "gripper state outside [0, 1]" in captured.err


def test_validate_reads_files_only_and_locate_is_not_imported_back():
    """rtcn.data.validate pulls in neither the simulator nor rtcn.data.locate (which imports it): no circle."""
    code = "import sys, rtcn.data.validate; print(sorted(m for m in sys.modules if m.startswith('rtcn.')))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "rtcn.data.validate" in loaded
    assert "rtcn.sim" not in loaded and "rtcn.data.locate" not in loaded, loaded


def test_lerobot_dataset_viz_reads_an_rtcn_dataset(tiny_dataset, tmp_path):
    """LeRobot's own viewer after README's set-up (`make` installs the `rtcn[viz]` extra, hence rerun-sdk):
    `lerobot-dataset-viz --save 1` renders an episode of an rtcn dataset into a rerun recording, no viewer
    needed. Before the extra it failed at `import rerun`."""
    repo_id, root = tiny_dataset
    cmd = [sys.executable, "-m", "lerobot.scripts.lerobot_dataset_viz", "--repo-id", repo_id, "--root", str(root)]
    cmd += ["--episode-index", "1", "--save", "1", "--output-dir", str(tmp_path), "--num-workers", "0"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    (recording,) = tmp_path.glob("*.rrd")
    assert recording.stat().st_size > 10_000  # frames of both cameras, not an empty recording
