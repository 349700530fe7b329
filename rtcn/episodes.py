"""Read one recorded episode back from a LeRobotDataset as numpy arrays (for replay and eval)."""

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rtcn.dataset_features import ACTION, EEF_POS, IMAGE_KEY_PREFIX, STATE, camera_from_key
from rtcn.errors import RtcnError
from rtcn.hub.load import resolve_dataset
from rtcn.robots import robot_from_task

DEFAULT_REPO_ID = "local/rtcn"


@dataclass
class Episode:
    index: int
    robot: str
    images: dict[str, np.ndarray]  # camera -> (T, H, W, 3) uint8
    eef_pos: np.ndarray  # (T, 3) achieved, world frame, metres
    action: np.ndarray  # (T, 4) commanded eef target + gripper
    state: np.ndarray  # (T, 8)
    fps: int

    def __len__(self) -> int:
        return len(self.eef_pos)

    @property
    def cameras(self) -> list[str]:
        return list(self.images)


def _collection_repo_id(root: Path | None) -> str | None:
    """The repo id a local collection was written with (LeRobot wants one even for a local root)."""
    meta = Path(root) / "meta" / "rtcn_collection.json" if root is not None else None
    return json.loads(meta.read_text())["repo_id"] if meta is not None and meta.exists() else None


def dataset_repo_id(root: Path) -> str:
    return _collection_repo_id(root) or DEFAULT_REPO_ID


def open_dataset(root: Path | None, repo_id: str | None = None, episodes: list[int] | None = None):
    """LeRobotDataset at `root`, or downloaded by `repo_id` (rtcn.hub.resolve_dataset gives clear errors)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    repo_id, root = locate_dataset(root, repo_id)
    return LeRobotDataset(repo_id, root=root, episodes=episodes)


def locate_dataset(root: Path | None, repo_id: str | None = None) -> tuple[str, Path]:
    """(repo id, local root) from `--root` and/or `--repo-id`; a local collection keeps its recorded repo id."""
    return resolve_dataset(repo_id or _collection_repo_id(root), root)


def check_episode(index: int, total: int) -> int:
    if not 0 <= index < total:
        raise RtcnError(f"episode {index} is out of range; the dataset has episodes 0..{total - 1}")
    return index


def load_episode(root: Path | None, episode_index: int, repo_id: str | None = None) -> Episode:
    """Decode every frame of one episode (all cameras) into memory."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    repo_id, root = locate_dataset(root, repo_id)
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    check_episode(episode_index, meta.total_episodes)
    for key in (EEF_POS, ACTION, STATE):
        if key not in meta.features:
            raise RtcnError(
                f"dataset lacks feature {key!r}; rtcn needs {EEF_POS}, {ACTION}, {STATE} (see rtcn collect)"
            )
    dataset = open_dataset(root, repo_id, episodes=[episode_index])
    items = [dataset[i] for i in range(len(dataset))]
    cams = [k for k in meta.features if k.startswith(IMAGE_KEY_PREFIX)]
    images = {
        camera_from_key(k): (np.stack([it[k].permute(1, 2, 0).numpy() for it in items]) * 255).round().astype(np.uint8)
        for k in cams
    }
    return Episode(
        index=episode_index,
        robot=robot_from_task(items[0]["task"]),
        images=images,
        eef_pos=np.stack([it[EEF_POS].numpy() for it in items]),
        action=np.stack([it[ACTION].numpy() for it in items]),
        state=np.stack([it[STATE].numpy() for it in items]),
        fps=meta.fps,
    )
