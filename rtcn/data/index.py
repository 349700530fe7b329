"""What an rtcn dataset holds, per episode, read from its metadata only (no video decoding): instant.

`read_index` opens a dataset once per command: it locates it and checks its files (`locate_dataset`), then
reads its index, the handle every later step of the command shares (`DatasetIndex`). `episode_robots` is
the one way the robot of each episode is read (from its task string, see `rtcn.robots.robot_task`); the
card, the eval, the env and the demo all go through it.
"""

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from lerobot.datasets import LeRobotDatasetMetadata

from rtcn.data.features import (
    EEF_POS,
    IMAGE_KEY_PREFIX,
    STATE,
    camera_from_key,
    camera_label_keys,
    image_key,
    joint_label_keys,
)
from rtcn.data.layout import register_collection_arms
from rtcn.data.locate import locate_dataset
from rtcn.errors import RtcnError
from rtcn.robots import robot_from_task

REQUIRED_FEATURES = (EEF_POS, STATE)


@dataclass(frozen=True)
class DatasetIndex:
    """The handle on an opened dataset: located and checked readable once (`read_index`), so the eval, its
    workers, the env, the episode reader and the checkpoint's training-split check take it instead of opening
    the dataset again (a LeRobot metadata load is seconds, the check a fraction of one). Picklable: an eval's
    worker processes get it in their plan."""

    root: Path
    repo_id: str
    fps: int
    cameras: tuple[str, ...]
    image_size: int
    robots: tuple[str, ...]  # robot of each episode, by episode index
    lengths: tuple[int, ...]  # frames of each episode
    # Whether every camera's labels (rtcn.data.features.CAMERA_LABEL_NAMES) are recorded: datasets collected
    # before rtcn recorded them lack them, and the keypoint reader cannot read those.
    has_camera_labels: bool = False
    # Whether every camera's joint labels (JOINT_LABEL_NAMES) are recorded, which policy.joint_keypoints trains on.
    has_joint_labels: bool = False

    def episodes_of(self, robots: list[str] | tuple[str, ...]) -> list[int]:
        return [i for i, robot in enumerate(self.robots) if robot in robots]

    def check_episodes(self, episodes: list[int]) -> list[int]:
        for ep in episodes:
            check_episode(ep, len(self.robots))
        return episodes

    @cached_property
    def stats(self) -> dict[str, dict[str, Any]]:
        """The dataset's meta/stats.json (LeRobot's per-feature stats over every frame), read once, by the
        function LeRobotDatasetMetadata reads it with."""
        from lerobot.datasets.io_utils import load_stats

        return load_stats(self.root)


def check_episode(index: int, total: int) -> int:
    if not 0 <= index < total:
        raise RtcnError(f"episode {index} is out of range; the dataset has episodes 0..{total - 1}")
    return index


def episode_robots(meta: LeRobotDatasetMetadata) -> tuple[str, ...]:
    """The robot of each episode, by episode index, from the first task of each (an arm from a spec is
    registered from the dataset's collection record first)."""
    register_collection_arms(Path(meta.root))
    return tuple(robot_from_task(tasks[0]) for tasks in meta.episodes["tasks"])


def require_features(root: Path, features: dict, required: tuple[str, ...] = REQUIRED_FEATURES) -> tuple[str, ...]:
    """The dataset's cameras, after checking it has `required` and at least one camera; else one RtcnError."""
    cameras = tuple(camera_from_key(k) for k in features if k.startswith(IMAGE_KEY_PREFIX))
    missing = [k for k in required if k not in features]
    missing += [] if cameras else [f"{IMAGE_KEY_PREFIX}*"]
    if missing:
        raise RtcnError(
            f"dataset {root} lacks the features rtcn needs: {', '.join(missing)} (has: {', '.join(features)}); "
            "rtcn reads datasets `rtcn collect` wrote"
        )
    return cameras


def index_of(meta: LeRobotDatasetMetadata, root: Path) -> DatasetIndex:
    """Index of the located dataset at `root` from LeRobot's metadata of it; raises when it lacks rtcn's features."""
    cameras = require_features(root, meta.features)
    return DatasetIndex(
        root=root,
        repo_id=meta.repo_id,
        fps=int(meta.fps),
        cameras=cameras,
        image_size=int(meta.features[image_key(cameras[0])]["shape"][0]),
        robots=episode_robots(meta),
        lengths=tuple(int(n) for n in meta.episodes["length"]),
        has_camera_labels=all(key in meta.features for key in camera_label_keys(list(cameras))),
        has_joint_labels=all(key in meta.features for key in joint_label_keys(list(cameras))),
    )


def read_index(root: Path | None, repo_id: str | None = None) -> DatasetIndex:
    """Open the rtcn dataset at `root` or `repo_id` (see `locate_dataset`): the command's one handle on it."""
    repo_id, root = locate_dataset(root, repo_id)
    return index_of(LeRobotDatasetMetadata(repo_id, root=root), root)
