"""Read one recorded episode back from a LeRobotDataset as numpy arrays (for replay, eval and the env)."""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rtcn.data.features import ACTION, CAMERA_KEY_PREFIX, EEF_POS, IMAGE_KEY_PREFIX, STATE, camera_from_key
from rtcn.data.index import check_episode, episode_robots, require_features
from rtcn.data.locate import locate_dataset
from rtcn.data.validate import episode_video_problems
from rtcn.errors import DamagedFileError


@dataclass
class Episode:
    index: int
    robot: str
    images: dict[str, np.ndarray]  # camera -> (T, H, W, 3) uint8
    eef_pos: np.ndarray  # (T, 3) achieved, world frame, metres
    action: np.ndarray  # (T, 4) commanded eef target + gripper
    state: np.ndarray  # (T, 8)
    fps: int
    # `observation.cameras.<cam>.<label>` -> (T, n): each camera's eef pixel and the camera as rendered (README's
    # feature table); empty for datasets recorded before rtcn wrote them
    camera_labels: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.eef_pos)

    @property
    def cameras(self) -> list[str]:
        return list(self.images)


class EpisodeReader:
    """Reads episodes of one dataset, loading LeRobot's metadata and parquet files once: each load costs
    about as long as decoding a 60-frame episode's videos, and an eval or a live rollout reads many episodes."""

    def __init__(self, root: Path | None, repo_id: str | None = None):
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        repo_id, root = locate_dataset(root, repo_id)
        self.dataset = LeRobotDataset(repo_id, root=root)
        require_features(root, self.dataset.meta.features, (EEF_POS, ACTION, STATE))
        self._robots = episode_robots(self.dataset.meta)
        self._image_keys = [k for k in self.dataset.meta.features if k.startswith(IMAGE_KEY_PREFIX)]
        self._camera_label_keys = [k for k in self.dataset.meta.features if k.startswith(CAMERA_KEY_PREFIX)]

    def read(self, episode_index: int) -> Episode:
        """Decode every frame of one episode (all cameras) into memory."""
        meta = self.dataset.meta
        check_episode(episode_index, meta.total_episodes)
        start, end = (int(meta.episodes[k][episode_index]) for k in ("dataset_from_index", "dataset_to_index"))
        try:
            items = [self.dataset[i] for i in range(start, end)]
        except Exception as err:  # PyAV, torchcodec and LeRobot's timestamp checks raise several types
            raise self._damaged(episode_index, err) from err
        images = {
            camera_from_key(k): (np.stack([it[k].permute(1, 2, 0).numpy() for it in items]) * 255)
            .round()
            .astype(np.uint8)
            for k in self._image_keys
        }
        return Episode(
            index=episode_index,
            robot=self._robots[episode_index],
            images=images,
            eef_pos=np.stack([it[EEF_POS].numpy() for it in items]),
            action=np.stack([it[ACTION].numpy() for it in items]),
            state=np.stack([it[STATE].numpy() for it in items]),
            fps=meta.fps,
            # (T, n) even for n = 1, which LeRobot hands over as one number a frame
            camera_labels={
                k: np.stack([it[k].numpy() for it in items]).reshape(len(items), -1) for k in self._camera_label_keys
            },
        )

    def _damaged(self, episode_index: int, err: Exception) -> Exception:
        """A DamagedFileError naming the first of the episode's video files that does not decode; `err` itself
        when they all do (then it is no file's fault). LeRobot's decoding errors do not say which file."""
        root = Path(self.dataset.root)
        problems = episode_video_problems(root, episode_index)
        if not problems:
            return err
        rel, problem = problems[0]
        what = problem.removeprefix(rel).strip() if problem.startswith(rel) else f"is damaged ({problem})"
        fix = (
            f"episode {episode_index} cannot be read: `rtcn validate --root {root}` lists every problem; "
            "collect or download the dataset again"
        )
        return DamagedFileError(root / rel, what, fix)


def load_episode(root: Path | None, episode_index: int, repo_id: str | None = None) -> Episode:
    """Decode every frame of one episode (all cameras) into memory; an `EpisodeReader` for several."""
    return EpisodeReader(root, repo_id).read(episode_index)
