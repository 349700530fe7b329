"""Which episodes an eval runs on: a dataset's per-episode robots, checked input, and the training split.

Read from the dataset's metadata only (no video decoding), so choosing episodes is instant.
"""

import math
from dataclasses import dataclass
from pathlib import Path

from lerobot.datasets import LeRobotDatasetMetadata

from rtcn.dataset_features import EEF_POS, IMAGE_KEY_PREFIX, STATE, camera_from_key
from rtcn.episodes import dataset_repo_id
from rtcn.errors import RtcnError, check_choice
from rtcn.robots import ROBOTS, robot_from_task

REQUIRED_FEATURES = (EEF_POS, STATE)


@dataclass(frozen=True)
class DatasetIndex:
    root: Path
    repo_id: str
    fps: int
    cameras: tuple[str, ...]
    image_size: int
    robots: tuple[str, ...]  # robot of each episode, by episode index
    lengths: tuple[int, ...]  # frames of each episode

    def episodes_of(self, robots: list[str] | tuple[str, ...]) -> list[int]:
        return [i for i, robot in enumerate(self.robots) if robot in robots]

    def check_episodes(self, episodes: list[int]) -> list[int]:
        for ep in episodes:
            if not 0 <= ep < len(self.robots):
                last = len(self.robots) - 1
                raise RtcnError(f"episode {ep} out of range; {self.root} has episodes 0..{last}")
        return episodes


def check_robots(robots: list[str]) -> list[str]:
    return [check_choice("robot", r, ROBOTS) for r in robots]


def read_index(root: Path, repo_id: str | None = None) -> DatasetIndex:
    """Index of an rtcn dataset at `root`; raises RtcnError when it is missing or lacks rtcn's features."""
    root = Path(root)
    if not (root / "meta" / "info.json").is_file():
        raise RtcnError(f"no LeRobot dataset at {root} (no meta/info.json); make one with `rtcn collect`")
    meta = LeRobotDatasetMetadata(repo_id or dataset_repo_id(root), root=root)
    cameras = tuple(camera_from_key(k) for k in meta.features if k.startswith(IMAGE_KEY_PREFIX))
    missing = [k for k in REQUIRED_FEATURES if k not in meta.features]
    missing += [] if cameras else [f"{IMAGE_KEY_PREFIX}*"]
    if missing:
        raise RtcnError(
            f"dataset {root} lacks the features rtcn eval needs: {', '.join(missing)} (has: {', '.join(meta.features)})"
        )
    episodes = meta.episodes
    return DatasetIndex(
        root=root,
        repo_id=meta.repo_id,
        fps=int(meta.fps),
        cameras=cameras,
        image_size=int(meta.features[f"{IMAGE_KEY_PREFIX}{cameras[0]}"]["shape"][0]),
        robots=tuple(robot_from_task(tasks[0]) for tasks in episodes["tasks"]),
        lengths=tuple(int(n) for n in episodes["length"]),
    )


def training_episodes(dataset_cfg: dict, index: DatasetIndex) -> set[int]:
    """Episodes a lerobot-train run learned from, given its saved `dataset` config.

    Mirrors `lerobot.datasets.factory.make_train_eval_datasets`: of the selected episodes, the last
    ceil(n * eval_split) of each task are held out.
    """
    base = dataset_cfg.get("episodes") or list(range(len(index.robots)))
    split = float(dataset_cfg.get("eval_split") or 0.0)
    by_robot: dict[str, list[int]] = {}
    for ep in base:
        by_robot.setdefault(index.robots[ep], []).append(ep)
    return {ep for eps in by_robot.values() for ep in eps[: len(eps) - math.ceil(len(eps) * split)]}
