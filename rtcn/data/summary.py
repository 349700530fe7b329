"""Figures of a collected dataset, read from its files: what the dataset card shows and what a push checks.

Everything comes from LeRobot's own metadata (info, episodes, stats, tasks) and from the collector's
`meta/rtcn_collection.json`, so the card describes the files actually uploaded, never a typed-in config.
"""

import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from lerobot.datasets.utils import DEFAULT_VIDEO_PATH, EPISODES_DIR, INFO_PATH, DatasetInfo

from rtcn.data.features import EEF_POS, camera_from_key
from rtcn.data.index import episode_robots
from rtcn.data.locate import COLLECTION_PATH, require_dataset
from rtcn.data.locate import read_collection as read_collection_file
from rtcn.data.validate import check_readable
from rtcn.errors import RtcnError

COLLECTION_KEYS = (
    "rtcn_version",
    "robots",
    "episodes_per_robot",
    "frames",
    "fps",
    "cameras",
    "image_size",
    "randomize",
    "seed",
    "workspace",
    "controller",
)
RECOLLECT = "collect it again with `rtcn collect`"
UPLOADED_DIRS = ("data", "meta", "videos")  # what push_to_hub uploads besides the card


@dataclass(frozen=True)
class DatasetSummary:
    """What one collected dataset holds; every field is read from the dataset's files."""

    root: Path
    codebase_version: str
    episodes_per_robot: dict[str, int]
    total_episodes: int
    total_frames: int
    episode_lengths: tuple[int, int]  # (shortest, longest) in frames
    fps: int
    cameras: list[str]
    image_shape: tuple[int, int, int]  # (height, width, channels) of every camera
    video_codec: str
    features: dict[str, dict[str, Any]]
    eef_pos_range: tuple[list[float], list[float]]  # observed (min, max) per axis, metres
    size_mb: float
    collection: dict[str, Any]  # meta/rtcn_collection.json as written by the collector
    info: DatasetInfo  # LeRobot's meta/info.json, which LeRobot's card shows as the dataset structure


def read_collection(root: Path) -> dict[str, Any]:
    """meta/rtcn_collection.json, checked to hold every key the card states."""
    collection = read_collection_file(root)
    if collection is None:
        raise RtcnError(
            f"{root} has no {COLLECTION_PATH} (lerobot-edit-dataset does not copy it), which rtcn's card is "
            "written from: only datasets `rtcn collect` or `rtcn merge` wrote get it; publish another with "
            f"LeRobot's own `LeRobotDataset(REPO_ID, root='{root}').push_to_hub()`"
        )
    missing = [key for key in COLLECTION_KEYS if key not in collection]
    if missing:
        raise RtcnError(f"{root / COLLECTION_PATH} lacks {', '.join(missing)}; {RECOLLECT}")
    return collection


def check_complete(root: Path, allow_partial: bool = False) -> None:
    """Raise unless `root` is a finalized dataset whose files hold every episode the collection asked for.

    `allow_partial` accepts a collection stopped early (Ctrl-C keeps the finished episodes, finalized).

    Runs on the raw files before LeRobot opens the dataset: LeRobot falls back to downloading from the Hub
    when local metadata is missing, which would turn "not finalized" into a confusing network error.
    """
    require_dataset(root)
    try:
        info = json.loads((root / INFO_PATH).read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:  # cut short, or overwritten with bytes
        raise RtcnError(f"{root} is damaged: {INFO_PATH} is not valid JSON ({err}); {RECOLLECT}") from None
    collection = read_collection(root)

    episode_files = sorted((root / EPISODES_DIR).glob("chunk-*/file-*.parquet"))
    episodes = [row for path in episode_files for row in _parquet(root, path).to_pylist()]
    if len(episodes) != info["total_episodes"]:
        raise RtcnError(
            f"{root} is not finalized: {INFO_PATH} counts {info['total_episodes']} episodes but "
            f"{EPISODES_DIR} holds {len(episodes)} (the writer stopped before finalize()); {RECOLLECT}"
        )
    frames = sum(_parquet(root, path, rows_only=True) for path in (root / "data").glob("chunk-*/file-*.parquet"))
    if frames != info["total_frames"]:
        raise RtcnError(
            f"{root} is incomplete: {INFO_PATH} counts {info['total_frames']} frames but data/ holds "
            f"{frames}; {RECOLLECT}"
        )
    video_keys = [key for key, ft in info["features"].items() if ft["dtype"] == "video"]
    for episode in episodes:
        for key in video_keys:
            video = DEFAULT_VIDEO_PATH.format(
                video_key=key,
                chunk_index=episode[f"videos/{key}/chunk_index"],
                file_index=episode[f"videos/{key}/file_index"],
            )
            if not (root / video).is_file():
                raise RtcnError(f"{root} is incomplete: episode {episode['episode_index']} needs {video}; {RECOLLECT}")
    expected = len(collection["robots"]) * collection["episodes_per_robot"]
    if expected != len(episodes) and not (allow_partial and len(episodes) < expected):
        raise RtcnError(
            f"{root} is incomplete: {COLLECTION_PATH} asks for {len(collection['robots'])} robots x "
            f"{collection['episodes_per_robot']} episodes = {expected}, the dataset holds {len(episodes)}; "
            f"{RECOLLECT}, or pass --allow-partial to publish the episodes it has"
        )
    check_readable(root)  # every file LeRobot will open is there and opens


def _parquet(root: Path, path: Path, rows_only: bool = False):
    """The table at `path` (or only its row count), or one RtcnError naming the damaged file."""
    try:
        return pq.read_metadata(path).num_rows if rows_only else pq.read_table(path)
    except Exception as err:  # pyarrow raises several types for a truncated or corrupt file
        rel = path.relative_to(root)
        raise RtcnError(
            f"{root} is damaged: {rel} cannot be read (truncated or corrupt: {str(err).splitlines()[0]}); {RECOLLECT}"
        ) from None


def uploaded_size_mb(root: Path) -> float:
    return sum(path.stat().st_size for d in UPLOADED_DIRS for path in (root / d).rglob("*") if path.is_file()) / 2**20


def summarize(root: Path, repo_id: str, allow_partial: bool = False) -> DatasetSummary:
    """Check `root` is complete (see `check_complete`), then read its figures through LeRobot's metadata."""
    root = Path(root)
    check_complete(root, allow_partial)
    return summary_of(root, LeRobotDatasetMetadata(repo_id, root=root))


def summary_of(root: Path, meta: LeRobotDatasetMetadata) -> DatasetSummary:
    """The figures of the complete dataset at `root` (`check_complete`), from LeRobot's metadata of it: the
    metadata a `LeRobotDataset` loaded serves, so a push loads it once."""
    lengths = list(meta.episodes["length"])
    robots = Counter(episode_robots(meta))
    shapes = {tuple(meta.features[key]["shape"]) for key in meta.video_keys}
    if len(shapes) != 1:
        raise RtcnError(f"{root}: cameras differ in image shape ({sorted(shapes)}); {RECOLLECT}")
    first_video = meta.features[meta.video_keys[0]]
    eef_stats = meta.stats[EEF_POS]
    return DatasetSummary(
        root=root,
        codebase_version=meta.info.codebase_version,
        episodes_per_robot=dict(robots),
        total_episodes=meta.total_episodes,
        total_frames=meta.total_frames,
        episode_lengths=(min(lengths), max(lengths)),
        fps=meta.fps,
        cameras=[camera_from_key(key) for key in meta.video_keys],
        image_shape=shapes.pop(),
        video_codec=first_video["info"]["video.codec"],
        features=meta.features,
        eef_pos_range=(
            [float(v) for v in eef_stats["min"]],
            [float(v) for v in eef_stats["max"]],
        ),
        size_mb=uploaded_size_mb(root),
        collection=read_collection(root),
        info=meta.info,
    )
