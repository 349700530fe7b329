"""Read one recorded episode back from a LeRobotDataset as numpy arrays (for replay, eval and the env)."""

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rtcn.data.features import ACTION, CAMERA_KEY_PREFIX, EEF_POS, IMAGE_KEY_PREFIX, STATE, camera_from_key
from rtcn.data.index import DatasetIndex, check_episode, index_of, require_features
from rtcn.data.locate import locate_dataset
from rtcn.data.validate import episode_video_problems
from rtcn.errors import DamagedFileError

if TYPE_CHECKING:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset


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
    """Reads episodes of one opened dataset (`index`), loading LeRobot's metadata and parquet files once: each
    load costs about as long as decoding a 60-frame episode's videos, and an eval or a live rollout reads many
    episodes. `dataset`: LeRobot's dataset at the index's root, when the caller has it (`open`)."""

    def __init__(self, index: DatasetIndex, dataset: "LeRobotDataset | None" = None):
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        self.index = index
        self.dataset = dataset if dataset is not None else LeRobotDataset(index.repo_id, root=index.root)
        require_features(index.root, self.dataset.meta.features, (EEF_POS, ACTION, STATE))
        self._image_keys = [k for k in self.dataset.meta.features if k.startswith(IMAGE_KEY_PREFIX)]
        self._camera_label_keys = [k for k in self.dataset.meta.features if k.startswith(CAMERA_KEY_PREFIX)]

    @classmethod
    def open(cls, root: Path | None, repo_id: str | None = None) -> "EpisodeReader":
        """Open the dataset at `root` or `repo_id` (`locate_dataset`) for a command that reads only its episodes,
        its index taken from the metadata LeRobot loads for the frames: one metadata load, not two."""
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        repo_id, root = locate_dataset(root, repo_id)
        dataset = LeRobotDataset(repo_id, root=root)
        return cls(index_of(dataset.meta, root), dataset)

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
            robot=self.index.robots[episode_index],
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
    return EpisodeReader.open(root, repo_id).read(episode_index)
