"""`rtcn validate`: check a LeRobot v3 dataset written by `rtcn collect` end to end, from its files.

Metadata against files (totals, episode ranges, every referenced parquet and mp4 present and readable),
every episode's frames in every video (count and size), the documented features and shapes, the cameras
the collection recorded (meta/rtcn_collection.json, when there is one), one robot per episode agreeing with
its task, no NaN or Inf, actions inside the workspace box, the arm following its actions (rtcn.path_following: the
collector's own acceptance test), gripper state in [0, 1], the camera labels (when
recorded: all of them, and each frame's pixel the projection of its end-effector through its camera),
meta/stats.json agreeing with the data once it passed (`Report.stats`). Each problem is one line naming the file or episode;
`collect` runs this before it calls a collection finished, `push` before upload.
A leaf of `rtcn.data` but for `layout`: it reads files only, never the simulator.
"""

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from rtcn.data.features import (
    ACTION,
    CAMERA_KEY_PREFIX,
    EEF_IN_VIEW,
    EEF_PIXEL,
    EEF_POS,
    EXTRINSICS,
    IMAGE_KEY_PREFIX,
    INTRINSICS,
    JOINT_IN_VIEW,
    JOINT_PIXELS,
    ROBOT_INDEX,
    STATE,
    camera_from_key,
    camera_label_key,
    joint_label_keys,
    make_camera_label_features,
    make_features,
)
from rtcn.data.layout import COLLECTION_PATH, is_unfinished_collection, read_collection
from rtcn.errors import RtcnError
from rtcn.geometry import in_view, project
from rtcn.path_following import path_fault
from rtcn.robots import ROBOTS, WORKSPACE, robot_from_task

INFO = "meta/info.json"
EPISODES_DIR = "meta/episodes"
TASKS = "meta/tasks.parquet"
STATS = "meta/stats.json"
# meta/stats.json against the data: float32 stats, aggregated from per-episode ones (see `stat_agrees`).
STATS_RTOL, STATS_ATOL = 1e-4, 1e-6
VARIANCE_RTOL = 1e-5  # of the second moment mean^2 + std^2
# The first frames carry the arm from its home pose into the box; targets stay within this margin (m).
ACTION_MARGIN = 0.15
MAX_LISTED = 20  # problems listed in a report; the count covers all
# A recorded pixel against the projection of the recorded end-effector through the recorded camera: both come
# from float32 columns, so they agree to far below a pixel when they were written together.
PIXEL_TOLERANCE = 0.01


@dataclass
class Report:
    root: Path
    episodes: int = 0
    frames: int = 0
    videos: int = 0  # mp4 files decoded
    problems: list[str] = field(default_factory=list)
    unfollowed: list[int] = field(default_factory=list)  # episodes whose arm did not follow its path (in `problems`)
    documented: set[str] = field(default_factory=set)  # features present with their documented dtype and shape
    # count/min/max/mean/std of each documented non-video feature over every frame, from the data files: what
    # meta/stats.json (LeRobot's stats, which the policy's normalizer copies) must agree with.
    stats: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.problems

    @property
    def only_unfollowed(self) -> bool:
        """Sound files whose only problems are episodes whose arm did not follow its path: drop those episodes
        (`lerobot-edit-dataset`) and the rest is a dataset."""
        return bool(self.problems) and len(self.unfollowed) == len(self.problems)

    def lines(self) -> list[str]:
        head = f"{self.root}: {self.episodes} episodes, {self.frames} frames, {self.videos} video files decoded"
        if self.ok:
            return [f"{head}: OK"]
        shown = [f"  - {p}" for p in self.problems[:MAX_LISTED]]
        more = len(self.problems) - MAX_LISTED
        return [f"{head}: {len(self.problems)} problem(s)", *shown, *([f"  ... and {more} more"] if more > 0 else [])]


class _Stop(Exception):
    """A problem after which the remaining checks cannot run."""


def _read_info(root: Path, report: Report) -> dict[str, Any]:
    path = root / INFO
    if is_unfinished_collection(root):
        raise _Stop("an unfinished collection: complete it with `rtcn collect --resume` (same arguments)")
    if not path.is_file():
        raise _Stop(f"{INFO} is missing: not a LeRobot dataset (an unfinished collection? see rtcn collect --resume)")
    try:
        info = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:  # cut short, or overwritten with bytes
        raise _Stop(f"{INFO} is not valid JSON ({err})") from None
    if not isinstance(info, dict):
        raise _Stop(f"{INFO} is not valid JSON (an object expected)")
    for key in ("codebase_version", "fps", "features", "total_episodes", "total_frames", "data_path", "video_path"):
        if key not in info:
            raise _Stop(f"{INFO} lacks {key!r}")
    if not str(info["codebase_version"]).startswith("v3"):
        raise _Stop(f"{INFO}: codebase_version {info['codebase_version']} is not LeRobot v3")
    return info


def _check_cameras(root: Path, cameras: list[str], report: Report) -> None:
    """The dataset's cameras are the ones its collection recorded (when it has meta/rtcn_collection.json)."""
    try:
        record = read_collection(root)
    except RtcnError as err:
        report.problems.append(str(err))
        return
    recorded = (record or {}).get("cameras")
    if recorded is not None and set(recorded) != set(cameras):
        report.problems.append(
            f"{INFO} has the cameras {', '.join(cameras) or 'none'}; {COLLECTION_PATH} records {', '.join(recorded)}"
        )


def _check_features(root: Path, info: dict[str, Any], report: Report) -> tuple[list[str], list[str], int]:
    """(video keys, their cameras, image size); a missing or misshapen documented feature is a problem (its values are
    then not checked: they are not what the checks expect)."""
    features = info["features"]
    video_keys = [k for k, f in features.items() if f.get("dtype") == "video"]
    cameras = [camera_from_key(k) for k in video_keys if k.startswith(IMAGE_KEY_PREFIX)]
    _check_cameras(root, cameras, report)
    if not cameras:
        raise _Stop(f"{INFO} has no {IMAGE_KEY_PREFIX}* video feature: not a dataset `rtcn collect` wrote")
    size = int(features[video_keys[0]]["shape"][0])
    expected = make_features(cameras, size)
    labels = make_camera_label_features(cameras)
    if not any(key.startswith(CAMERA_KEY_PREFIX) for key in features):  # written before the camera labels
        expected = {key: spec for key, spec in expected.items() if key not in labels}
    elif not any(key in features for key in joint_label_keys(cameras)):  # written before the joint labels
        expected = {key: spec for key, spec in expected.items() if key not in joint_label_keys(cameras)}
    for key, spec in expected.items():
        got = features.get(key)
        if got is None:
            report.problems.append(f"feature {key!r} is missing from {INFO}")
        elif got.get("dtype") != spec["dtype"] or list(got.get("shape", [])) != list(spec["shape"]):
            report.problems.append(
                f"feature {key!r} is {got.get('dtype')} {list(got.get('shape', []))}, "
                f"documented {spec['dtype']} {list(spec['shape'])}"
            )
        else:
            report.documented.add(key)
    return video_keys, cameras, size


def _read_parquet(root: Path, rel: str, report: Report) -> pd.DataFrame | None:
    path = root / rel
    if not path.is_file():
        report.problems.append(f"{rel} is missing")
        return None
    try:
        return pq.read_table(path).to_pandas()
    except Exception as err:  # pyarrow raises several types for a truncated or corrupt file
        report.problems.append(f"{rel} cannot be read (truncated or corrupt: {str(err).splitlines()[0]})")
        return None


def _read_episodes(root: Path, info: dict[str, Any], report: Report) -> pd.DataFrame:
    files = sorted((root / EPISODES_DIR).glob("chunk-*/file-*.parquet"))
    if not files:
        raise _Stop(f"{EPISODES_DIR}/ holds no episode metadata")
    frames = [_read_parquet(root, str(f.relative_to(root)), report) for f in files]
    if any(f is None for f in frames):
        raise _Stop("episode metadata unreadable; the remaining checks need it")
    episodes = pd.concat(frames, ignore_index=True).sort_values("episode_index", ignore_index=True)
    n, total = len(episodes), int(info["total_episodes"])
    if n != total or list(episodes["episode_index"]) != list(range(n)):
        report.problems.append(
            f"{INFO} says {total} episodes, {EPISODES_DIR}/ lists {n} (indices must be 0..{total - 1})"
        )
    lengths = episodes["length"].to_numpy()
    if int(lengths.sum()) != int(info["total_frames"]):
        report.problems.append(
            f"{INFO} says {info['total_frames']} frames, the episodes add up to {int(lengths.sum())}"
        )
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    if not np.array_equal(episodes["dataset_from_index"].to_numpy(), starts) or not np.array_equal(
        episodes["dataset_to_index"].to_numpy(), starts + lengths
    ):
        report.problems.append(f"{EPISODES_DIR}/: episode frame ranges are not contiguous from 0")
    report.episodes, report.frames = n, int(lengths.sum())
    return episodes


def _has_video_files(episodes: pd.DataFrame, key: str, report: Report) -> bool:
    """Whether the episode metadata says where video feature `key`'s files are; if not, that is a problem."""
    if f"videos/{key}/chunk_index" in episodes:
        return True
    report.problems.append(f"{EPISODES_DIR}/ gives no video file for {key}, a video feature in {INFO}")
    return False


def _file_groups(episodes: pd.DataFrame, prefix: str) -> dict[tuple[int, int], pd.DataFrame]:
    keys = episodes[[f"{prefix}/chunk_index", f"{prefix}/file_index"]].astype(int).itertuples(index=False)
    groups: dict[tuple[int, int], list[int]] = {}
    for row, key in enumerate(keys):
        groups.setdefault(tuple(key), []).append(row)
    return {key: episodes.iloc[rows] for key, rows in groups.items()}


def _check_data(
    root: Path, info: dict[str, Any], episodes: pd.DataFrame, cameras: list[str], size: int, report: Report
) -> None:
    values: dict[str, list[np.ndarray]] = {}
    tasks = _read_parquet(root, TASKS, report)
    task_names = (
        {} if tasks is None else {int(i): str(t) for t, i in zip(tasks.index, tasks["task_index"], strict=True)}
    )
    for (chunk, file), eps in _file_groups(episodes, "data").items():
        rel = info["data_path"].format(chunk_index=chunk, file_index=file)
        data = _read_parquet(root, rel, report)
        if data is None:
            continue
        for ep in eps.to_dict("records"):
            index, length = int(ep["episode_index"]), int(ep["length"])
            rows = data[data["episode_index"] == index]
            where = f"episode {index} ({rel})"
            if len(rows) != length:
                report.problems.append(f"{where}: {len(rows)} frames in the data, {length} in the metadata")
                continue
            if list(rows["frame_index"]) != list(range(length)):
                report.problems.append(f"{where}: frame_index is not 0..{length - 1}")
            _check_episode_values(rows, where, task_names, report)
            _check_followed(rows, index, where, int(info["fps"]), report)
            _check_camera_labels(rows, where, cameras, size, report)
            for key in report.documented & set(rows.columns):
                values.setdefault(key, []).append(np.stack(rows[key].to_numpy()).reshape(len(rows), -1))
    if report.ok:  # bad values have no meaningful stats (an Inf makes the std NaN)
        report.stats = {key: _stats(np.concatenate(parts)) for key, parts in values.items()}


def _stats(values: np.ndarray) -> dict[str, np.ndarray]:
    """The stats LeRobot keeps per feature (population std), from every frame's values."""
    values = values.astype(np.float64)
    return {
        "count": np.array([len(values)]),
        "min": values.min(axis=0),
        "max": values.max(axis=0),
        "mean": values.mean(axis=0),
        "std": values.std(axis=0),
    }


def stat_agrees(name: str, stored: np.ndarray, computed: dict[str, np.ndarray]) -> bool:
    """Whether the stored stat `name` is the data's (`computed`, from `_stats`) to float32 rounding.

    LeRobot aggregates the std of several episodes from their means and variances in float32 (E[x^2] - mean^2),
    which keeps the variance only to a few float32 steps of the second moment: a quaternion component of mean
    0.7 and std 0.001 comes out 0.4% off. So a std is compared as a variance, relative to that moment."""
    if name == "std":
        moment = computed["mean"] ** 2 + computed["std"] ** 2
        return bool(np.all(np.abs(stored**2 - computed["std"] ** 2) <= VARIANCE_RTOL * moment + STATS_ATOL**2))
    return bool(np.allclose(stored, computed[name], rtol=STATS_RTOL, atol=STATS_ATOL))


def _read_stats_file(root: Path, report: Report) -> dict[str, Any] | None:
    """meta/stats.json parsed, or None with the problem reported (missing, cut short, not JSON)."""
    path = root / STATS
    if not path.is_file():
        report.problems.append(f"{STATS} is missing")
        return None
    try:
        recorded = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        report.problems.append(f"{STATS} is not valid JSON ({err})")
        return None
    if not isinstance(recorded, dict):
        report.problems.append(f"{STATS} is not valid JSON (an object expected)")
        return None
    return recorded


def _check_stats(root: Path, report: Report) -> None:
    """meta/stats.json agrees with the data (`stat_agrees`): LeRobot aggregates it from per-episode stats, at
    collection and when lerobot-edit-dataset deletes, splits or merges episodes."""
    recorded = _read_stats_file(root, report)
    if recorded is None:
        return
    for key, computed in report.stats.items():
        for name, value in computed.items():
            stored = recorded.get(key, {}).get(name)
            if stored is None:
                report.problems.append(f"{STATS} lacks {key} {name}")
            elif not stat_agrees(name, np.ravel(stored), computed):
                report.problems.append(
                    f"{STATS}: {key} {name} is {np.round(np.ravel(stored), 6).tolist()}, the data's is "
                    f"{np.round(value, 6).tolist()} (recompute it: lerobot-edit-dataset --operation.type "
                    "recompute_stats)"
                )


def _check_episode_values(rows: pd.DataFrame, where: str, task_names: dict[int, str], report: Report) -> None:
    checked = report.documented
    for col in rows.columns:
        values = np.stack(rows[col].to_numpy()) if rows[col].dtype == object else rows[col].to_numpy()
        if np.issubdtype(values.dtype, np.floating) and not np.all(np.isfinite(values)):
            report.problems.append(f"{where}: {col} holds NaN or Inf")
    if ROBOT_INDEX in rows and ROBOT_INDEX in checked:
        robots = np.unique(np.stack(rows[ROBOT_INDEX].to_numpy()))
        if len(robots) != 1 or not 0 <= robots[0] < len(ROBOTS):
            report.problems.append(f"{where}: {ROBOT_INDEX} takes values {robots.tolist()}, want one robot")
        else:
            task_ids = rows["task_index"].unique()
            try:
                named = {robot_from_task(task_names[int(t)]) for t in task_ids}
            except (KeyError, RtcnError):
                named = {"?"}
            if named != {ROBOTS[robots[0]]}:
                report.problems.append(f"{where}: robot {ROBOTS[robots[0]]} but its task names {sorted(named)}")
    if ACTION in rows and ACTION in checked:
        xyz = np.stack(rows[ACTION].to_numpy())[:, :3]
        outside = [t for t, p in enumerate(xyz) if not WORKSPACE.contains(p, tol=ACTION_MARGIN)]
        if outside:
            report.problems.append(
                f"{where}: {len(outside)} action(s) outside the workspace box, first at frame {outside[0]}"
            )
    if STATE in rows and STATE in checked:
        grip = np.stack(rows[STATE].to_numpy())[:, -1]
        if np.any((grip < 0) | (grip > 1)):
            report.problems.append(f"{where}: gripper state outside [0, 1]")


def _check_followed(rows: pd.DataFrame, index: int, where: str, fps: int, report: Report) -> None:
    """The arm followed its commanded path (rtcn.path_following, the collector's own acceptance test): an
    episode written before the collector checked, or edited since, may hold an arm that did not."""
    if not {EEF_POS, ACTION} <= report.documented:
        return
    achieved = np.stack(rows[EEF_POS].to_numpy())
    targets = np.stack(rows[ACTION].to_numpy())[:, :3]
    if not (np.all(np.isfinite(achieved)) and np.all(np.isfinite(targets))):
        return  # reported as NaN or Inf
    fault = path_fault(achieved, targets, fps)
    if fault is not None:
        report.problems.append(f"{where}: the arm did not follow its path ({fault.check}): {fault.describe()}")
        report.unfollowed.append(index)


def _check_camera_labels(rows: pd.DataFrame, where: str, cameras: list[str], size: int, report: Report) -> None:
    """Each camera's recorded pixel is the projection of the recorded end-effector through the recorded camera,
    and its in-view flag says whether that pixel is in the image: labels that drifted from their frames would
    teach a keypoint reader the wrong place."""
    for cam in cameras:
        keys = {label: camera_label_key(cam, label) for label in (EEF_PIXEL, EEF_IN_VIEW, INTRINSICS, EXTRINSICS)}
        if not {EEF_POS, *keys.values()} <= report.documented:
            continue
        eef, pixel, visible, intr, ext = (
            np.stack(rows[key].to_numpy()).reshape(len(rows), -1).astype(np.float64)
            for key in (EEF_POS, *keys.values())
        )
        projected, depth = project(eef, intr, ext)
        off = np.flatnonzero(np.abs(projected - pixel).max(axis=1) > PIXEL_TOLERANCE)
        if len(off):
            report.problems.append(
                f"{where}: {keys[EEF_PIXEL]} is not where {EEF_POS} projects through the recorded camera at "
                f"{len(off)} frame(s), first at frame {off[0]}"
            )
        if np.any(in_view(pixel, depth, size, size) != (visible[:, 0] > 0.5)):
            report.problems.append(f"{where}: {keys[EEF_IN_VIEW]} disagrees with {keys[EEF_PIXEL]} and the image size")
        _check_joint_labels(rows, where, cam, size, report)


def _check_joint_labels(rows: pd.DataFrame, where: str, cam: str, size: int, report: Report) -> None:
    """A camera's joint labels: each slot in view (1) has its pixel inside the image, each other slot (0) the pixel
    (0, 0), and nothing else (a dataset written before the joint labels has none to check)."""
    pixel_key, view_key = camera_label_key(cam, JOINT_PIXELS), camera_label_key(cam, JOINT_IN_VIEW)
    if not {pixel_key, view_key} <= report.documented:
        return
    pixels = np.stack(rows[pixel_key].to_numpy()).reshape(len(rows), -1, 2).astype(np.float64)
    shown = np.stack(rows[view_key].to_numpy()).reshape(len(rows), -1).astype(np.float64)
    inside = (pixels >= 0).all(-1) & (pixels < size).all(-1)
    bad = ~np.isin(shown, (0.0, 1.0)) | ((shown == 1) & ~inside) | ((shown == 0) & (pixels != 0).any(-1))
    frames = np.flatnonzero(bad.any(axis=1))
    if len(frames):
        report.problems.append(
            f"{where}: {view_key} disagrees with {pixel_key} and the image size at {len(frames)} frame(s), first at "
            f"frame {frames[0]} (in view: 1 and inside the image; otherwise 0 and the pixel (0, 0))"
        )


def _decode_times(path: Path, report: Report, rel: str, size: int | None) -> np.ndarray | None:
    """The timestamp of every frame of the video at `path`, checking each is `size` square (None: any size)."""
    import av

    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                report.problems.append(f"{rel} holds no video stream (truncated or not a video)")
                return None
            stream = container.streams.video[0]
            times, bad = [], None
            for frame in container.decode(stream):
                times.append(float(frame.time))
                if bad is None and size is not None and (frame.height, frame.width) != (size, size):
                    bad = f"{rel}: frames are {frame.width}x{frame.height}, the feature says {size}x{size}"
    except Exception as err:  # PyAV raises InvalidDataError and others for a broken file
        report.problems.append(f"{rel} does not decode ({str(err).splitlines()[0]})")
        return None
    if bad:
        report.problems.append(bad)
    report.videos += 1
    return np.asarray(times)


def _check_videos(
    root: Path, info: dict[str, Any], episodes: pd.DataFrame, keys: list[str], size: int | None, report: Report
) -> None:
    half_frame = 0.5 / float(info["fps"])
    for key in keys:
        if not _has_video_files(episodes, key, report):
            continue
        for (chunk, file), eps in _file_groups(episodes, f"videos/{key}").items():
            rel = info["video_path"].format(video_key=key, chunk_index=chunk, file_index=file)
            if not (root / rel).is_file():
                report.problems.append(f"{rel} is missing")
                continue
            times = _decode_times(root / rel, report, rel, size)
            if times is None:
                continue
            for ep in eps.to_dict("records"):
                start, end = ep[f"videos/{key}/from_timestamp"], ep[f"videos/{key}/to_timestamp"]
                n = int(np.sum((times >= start - half_frame) & (times < end - half_frame)))
                if n != ep["length"]:
                    report.problems.append(
                        f"episode {ep['episode_index']}, {key}: {n} video frames in {rel}, want {ep['length']}"
                    )


def validate_dataset(root: Path, decode_videos: bool = True) -> Report:
    """Every check above on the dataset at `root`; never raises for a problem in the files."""
    root = Path(root)
    report = Report(root)
    try:
        info = _read_info(root, report)
        keys, cameras, size = _check_features(root, info, report)
        episodes = _read_episodes(root, info, report)
        _check_data(root, info, episodes, cameras, size, report)
        if report.ok:  # stats of bad values would disagree too: each bad value is one problem, as itself
            _check_stats(root, report)
        if decode_videos:
            _check_videos(root, info, episodes, keys, size, report)
    except _Stop as stop:
        report.problems.append(str(stop))
    return report


def episode_video_problems(root: Path, episode: int) -> list[tuple[str, str]]:
    """(file, problem) for each video file of episode `episode` that `rtcn validate` finds wrong (missing,
    cut, not decoding, too few of the episode's frames), the file relative to `root`, the problem worded as
    the validator words it; empty when they are sound. For a reader whose decoding failed, to name the file:
    LeRobot's error does not say which."""
    report = Report(root)
    try:
        info = _read_info(root, report)
        episodes = _read_episodes(root, info, report)
    except _Stop as stop:
        return [(INFO, str(stop))]
    row = episodes[episodes["episode_index"] == episode]
    found = []
    for key in [key for key, ft in info["features"].items() if ft.get("dtype") == "video"]:
        videos = Report(root)
        _check_videos(root, info, row, [key], None, videos)
        if not videos.problems:
            continue
        if f"videos/{key}/chunk_index" not in row:
            found.append((EPISODES_DIR, videos.problems[0]))
            continue
        chunk, file = (int(row[f"videos/{key}/{part}_index"].iloc[0]) for part in ("chunk", "file"))
        found.append((info["video_path"].format(video_key=key, chunk_index=chunk, file_index=file), videos.problems[0]))
    return found


def _readable_problems(root: Path) -> list[str]:
    """The structural checks only (no values read, no frames decoded): metadata (info, episodes, tasks, stats)
    parses and agrees with its totals, and every parquet and mp4 file it references is there and opens. What
    LeRobot needs to load."""
    import av

    report = Report(root)
    try:
        info = _read_info(root, report)
        episodes = _read_episodes(root, info, report)
    except _Stop as stop:
        return [*report.problems, str(stop)]
    for (chunk, file), eps in _file_groups(episodes, "data").items():
        rel = info["data_path"].format(chunk_index=chunk, file_index=file)
        try:
            rows = pq.read_metadata(root / rel).num_rows
        except FileNotFoundError:
            report.problems.append(f"{rel} is missing")
            continue
        except Exception as err:  # pyarrow raises several types for a truncated or corrupt file
            report.problems.append(f"{rel} cannot be read (truncated or corrupt: {str(err).splitlines()[0]})")
            continue
        if rows != int(eps["length"].sum()):
            report.problems.append(
                f"{rel} holds {rows} frames, {EPISODES_DIR}/ gives its episodes {eps['length'].sum()}"
            )
    _read_parquet(root, TASKS, report)
    _read_stats_file(root, report)
    video_keys = [key for key, ft in info["features"].items() if ft.get("dtype") == "video"]
    for key in video_keys:
        if not _has_video_files(episodes, key, report):
            continue
        for chunk, file in _file_groups(episodes, f"videos/{key}"):
            rel = info["video_path"].format(video_key=key, chunk_index=chunk, file_index=file)
            if not (root / rel).is_file():
                report.problems.append(f"{rel} is missing")
                continue
            try:
                with av.open(str(root / rel)) as container:
                    if not container.streams.video:
                        report.problems.append(f"{rel} holds no video stream (truncated or not a video)")
            except Exception as err:  # PyAV raises InvalidDataError and others for a broken file
                report.problems.append(f"{rel} does not open as a video ({str(err).splitlines()[0]})")
    return report.problems


def check_readable(root: Path) -> Path:
    """`root` if LeRobot can load it (see `_readable_problems`), else one RtcnError naming the first problem.

    Every reader goes through this before LeRobot opens a dataset: LeRobot turns a missing file into a Hub
    download and a damaged one into a traceback from deep inside `datasets` or pyarrow.
    """
    root = Path(root)
    problems = _readable_problems(root)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise RtcnError(f"{root} is damaged: {problems[0]}{more}; `rtcn validate --root {root}` lists every problem")
    return root
