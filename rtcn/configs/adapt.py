"""`rtcn adapt`'s settings: which policy to fine-tune on which labelled episodes of a new arm (rtcn.runs.adapt)."""

from dataclasses import dataclass
from pathlib import Path


@dataclass
class AdaptConfig:
    """Fine-tune `policy` inside lerobot-train on the labelled frames of `episodes` of the dataset at `root`."""

    policy: str  # a run folder, checkpoints/<step>, its pretrained_model/, or a Hub model repo id
    episodes: list[int]  # the new arm's labelled episodes; the dataset's other episodes are not read
    out: Path  # new folder: the lerobot-train run, with OUT/pretrained_model the adapted policy
    root: Path | None = None
    repo_id: str | None = None
    steps: int = 300
    batch_size: int = 8
    # Peak learning rate (the policy's schedule: warm-up, then cosine); None: a tenth of the policy's own, since
    # the weights start trained (docs/learning.md, "Adapting to a new arm", has both).
    lr: float | None = None
    # Labelled frames per episode, evenly spaced over it (None: every frame): the rest only feed the
    # time-contrastive term, when the policy has one.
    frames: int | None = None
    num_workers: int = 2  # lerobot-train data loader processes
    # A JSON file of clicked gripper pixels (format: rtcn.runs.pixel_labels) that train the keypoint reader in
    # place of the dataset's labels, for video without a simulator's.
    pixel_labels: Path | None = None
