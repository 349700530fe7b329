"""`rtcn adapt`: fine-tune a tcn policy on a few labelled episodes (or frames) of an arm it has not seen, inside
lerobot-train (`--policy.path`), so that `rtcn eval` reads that arm with the adapted weights."""

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from rtcn.configs.adapt import AdaptConfig
from rtcn.data.features import camera_from_key, camera_label_keys, image_key, joint_label_keys
from rtcn.data.index import DatasetIndex, read_index
from rtcn.errors import RtcnError, check_positive
from rtcn.runs.checkpoint import CHECKPOINTS_DIR, LAST, PRETRAINED_DIR, Checkpoint, resolve_checkpoint
from rtcn.runs.pixel_labels import read_pixel_labels
from rtcn.runs.train import TrainJob, run_training

FINE_TUNE_LR_DIVISOR = 10  # the unset --lr: the policy's own peak rate over this (its weights start trained)


@dataclass(frozen=True)
class AdaptPlan:
    """What `run_adapt` trains: the checked inputs, the labelled frames, and the lerobot-train run."""

    checkpoint: Checkpoint
    index: DatasetIndex
    episodes: list[int]
    label_frames: list[int] | None  # dataset frame indices (LeRobot's `index`); None: every frame of the episodes
    job: TrainJob
    clicks: list[list[float]] | None = None  # `--pixel-labels` as policy rows; None: the dataset's labels

    def summary(self) -> str:
        """One line: what the adapted policy trained on."""
        robots = sorted({self.index.robots[ep] for ep in self.episodes})
        frames = sum(self.index.lengths[ep] for ep in self.episodes)
        labelled = frames if self.label_frames is None else len(self.label_frames)
        what = f"{labelled} labelled frames of {frames}"
        if self.clicks is not None:
            what = f"{len(self.clicks)} clicked pixels in {len({row[0] for row in self.clicks})} of {frames} frames"
        return (
            f"adapted {self.checkpoint.path} for {self.job.steps} steps on {', '.join(robots)} episodes "
            f"{' '.join(map(str, self.episodes))} ({what}): "
            f"{Path(self.job.output_dir) / PRETRAINED_DIR}"
        )


def labelled_frames(index: DatasetIndex, episodes: list[int], per_episode: int) -> list[int]:
    """`per_episode` frames of each episode, evenly spaced from its first to its last, as dataset frame indices."""
    starts = np.concatenate([[0], np.cumsum(index.lengths)])
    frames = []
    for ep in episodes:
        n = min(per_episode, index.lengths[ep])
        frames += [int(starts[ep] + f) for f in np.linspace(0, index.lengths[ep] - 1, n).round().astype(int)]
    return frames


def plan_adapt(config: AdaptConfig) -> AdaptPlan:
    """Every check that can run before lerobot-train starts, each one line: the steps, the episodes (in the
    dataset, no repeats), the frames, the policy, and the camera labels its reader needs."""
    check_positive("--steps", config.steps)
    check_positive("--batch-size", config.batch_size)
    if config.frames is not None:
        check_positive("--frames", config.frames)
    if not config.episodes or len(set(config.episodes)) != len(config.episodes):
        raise RtcnError(f"--episodes must be distinct and non-empty, got {' '.join(map(str, config.episodes))}")
    if Path(config.out).exists():
        raise RtcnError(f"--out {config.out} already exists; choose a new folder (lerobot-train refuses to overwrite)")
    index = read_index(config.root, config.repo_id)
    missing = [ep for ep in config.episodes if not 0 <= ep < len(index.robots)]
    if missing:
        raise RtcnError(
            f"--episodes {' '.join(map(str, missing))} not in {index.root}: it has episodes 0..{len(index.robots) - 1}"
        )
    checkpoint = resolve_checkpoint(config.policy)
    from lerobot.configs.policies import PreTrainedConfig

    policy_config = PreTrainedConfig.from_pretrained(checkpoint.path)
    policy_cameras = [camera_from_key(key) for key in policy_config.camera_keys]
    # The keypoint reader trains on any subset of its cameras; the regression head needs every one.
    cameras = [cam for cam in policy_cameras if cam in index.cameras]
    absent = [cam for cam in policy_cameras if cam not in index.cameras]
    if absent and (policy_config.reader != "keypoint" or not cameras):
        raise RtcnError(
            f"the policy reads cameras {' '.join(policy_cameras)}; {index.root} lacks {' '.join(absent)} (it has "
            f"{' '.join(index.cameras)})"
        )
    label_frames = None if config.frames is None else labelled_frames(index, config.episodes, config.frames)
    clicks = None
    if config.pixel_labels is not None:
        if policy_config.reader != "keypoint":
            raise RtcnError(f"--pixel-labels train the keypoint reader; {checkpoint.path} reads by regression")
        clicks = read_pixel_labels(config.pixel_labels, index, list(config.episodes), cameras)
        policy_config.pixel_labels = clicks  # they train in place of the recorded labels, the joints' included
    cams = list(index.cameras)
    labels = (camera_label_keys(cams) if index.has_camera_labels else []) + (
        joint_label_keys(cams) if index.has_joint_labels else []
    )
    policy_config.check_camera_labels([*(image_key(cam) for cam in cams), *labels])
    if config.lr is not None and not config.lr > 0:
        raise RtcnError(f"--lr must be positive, got {config.lr}")
    lr = config.lr if config.lr is not None else policy_config.optimizer_lr / FINE_TUNE_LR_DIVISOR
    overrides = [
        f"--dataset.episodes=[{','.join(map(str, config.episodes))}]",
        f"--policy.optimizer_lr={lr:g}",
        f"--save_freq={config.steps}",
        f"--log_freq={max(1, config.steps // 10)}",
        f"--num_workers={config.num_workers}",
    ]
    if label_frames is not None:
        overrides.append(f"--policy.label_frames=[{','.join(map(str, label_frames))}]")
    if clicks is not None:
        overrides.append(f"--policy.pixel_labels={json.dumps(clicks, separators=(',', ':'))}")
    job = TrainJob(
        index.root,
        index.repo_id,
        config.out,
        config.steps,
        config.batch_size,
        overrides=overrides,
        policy_path=checkpoint.path,
    )
    return AdaptPlan(checkpoint, index, list(config.episodes), label_frames, job, clicks)


def run_adapt(plan: AdaptPlan, quiet: bool = False) -> Path:
    """Train the plan; return OUT/pretrained_model, the adapted policy (a link to the run's last checkpoint)."""
    out = run_training(**asdict(plan.job), quiet=quiet)
    adapted = out / PRETRAINED_DIR
    os.symlink(Path(CHECKPOINTS_DIR) / LAST / PRETRAINED_DIR, adapted)
    return adapted
