"""Read one recorded episode back from a LeRobotDataset as numpy arrays (for replay, eval and the env)."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rtcn.data.features import ACTION, EEF_POS, IMAGE_KEY_PREFIX, STATE, camera_from_key
from rtcn.data.index import check_episode, episode_robots, require_features
from rtcn.data.locate import locate_dataset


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


def load_episode(root: Path | None, episode_index: int, repo_id: str | None = None) -> Episode:
    """Decode every frame of one episode (all cameras) into memory."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    repo_id, root = locate_dataset(root, repo_id)
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    require_features(root, meta.features, (EEF_POS, ACTION, STATE))
    check_episode(episode_index, meta.total_episodes)
    dataset = LeRobotDataset(repo_id, root=root, episodes=[episode_index])
    items = [dataset[i] for i in range(len(dataset))]
    cams = [k for k in meta.features if k.startswith(IMAGE_KEY_PREFIX)]
    images = {
        camera_from_key(k): (np.stack([it[k].permute(1, 2, 0).numpy() for it in items]) * 255).round().astype(np.uint8)
        for k in cams
    }
    return Episode(
        index=episode_index,
        robot=episode_robots(meta)[episode_index],
        images=images,
        eef_pos=np.stack([it[EEF_POS].numpy() for it in items]),
        action=np.stack([it[ACTION].numpy() for it in items]),
        state=np.stack([it[STATE].numpy() for it in items]),
        fps=meta.fps,
    )
