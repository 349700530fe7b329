"""Learning study: which set-up makes the tcn policy read the end-effector position from pixels.

Screens variants of the real `TCNPolicy` (the same config, encoder, losses, augmentation and `forward` that
lerobot-train runs) on frames decoded once and held in memory, each for the same wall-clock budget on this
machine, and measures the held-out end-effector error as it trains. Stages:

- `screen`: regression only (tcn_weight 0) around the package defaults, one axis changed per variant:
  view fusion, encoder width and normalisation, batch size, learning rate and schedule, augmentation,
  image size, independent moments vs temporal stacks.
- `randomization`: what each domain-randomization part costs: the defaults trained and evaluated on datasets
  collected with the same plan and seed (so the same motions) and more parts randomized each time: none,
  colours, colours + lighting, and all three with camera jitter (`--root`, the default collection). The
  other three datasets are named with `--variant-roots NAME=DIR`.
- `colours-per-camera`: regression vs multi-view n-pairs on the default collection (one colour draw per
  frame, shared by the cameras) and on one where every camera draws its own colours, which removes the
  colour match between views that n-pairs can exploit.
- `tcn`: the TCN question at the defaults: supervised-only vs single-view triplet vs multi-view triplet vs
  n-pairs on held-out episodes, leave-one-robot-out (strict, and with the left-out arm's videos unlabelled
  for the TCN loss), and 10% of the episodes labelled.
- `unseen-arm`: the levers for reading an arm never labelled (UR5e, on a six-arm collection): training on five
  arms vs three, and the time-contrastive term on all six arms' video with UR5e's unlabelled (regression on
  the labelled arms only), at the seed's weight and a lower one, single-view triplet and multi-view n-pairs;
  and colour channels shuffled per image, regression only.

- `reader`: how the end-effector is read, on the five arms other than UR5e and on UR5e never trained on:
  today's regressor (a head over the embeddings) against the keypoint reader (a heatmap per camera at the
  recorded gripper pixel, triangulated through the recorded cameras), each with today's trunk and a dilated
  one (wider receptive field); the left-out arm's and the seen arms' held-out errors in the same row.
- `tcn-keypoint`: the time-contrastive verdict again, in stage `reader`'s best set-up (the keypoint reader,
  UR5e left out): regression alone against the term on every arm's video with UR5e's unlabelled, single-view
  triplet at the seed's weight and a lower one, and multi-view n-pairs with colour channels shuffled per image.
- `meshes`: the quality guard of the simplified meshes (rtcn.sim.meshes): the keypoint reader trained on
  robosuite's full meshes (`--root`) and on a collection of the same plan and seed drawn from the simplified
  ones (`--variant-roots`), each also reading the other's held-out episodes: the same motions, other renders.

Each stage owns a section of docs/learning.md (between its BEGIN/END markers) and a figure; every number
there is written by this script, with the command line that ran it. Per-variant results are saved as JSON
under --results-dir as they finish, so an interrupted study resumes where it stopped.

    python benchmarks/learning_study.py --root DATASET --stage screen [--budget-s 150] [--only NAME ...]
"""

import argparse
import hashlib
import json
import math
import os
import platform
import shlex
import sys
import time
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets import LeRobotDatasetMetadata
from lerobot.utils.feature_utils import dataset_to_policy_features
from tqdm.auto import tqdm

from rtcn.data.episodes import EpisodeReader
from rtcn.data.features import CAMERA_KEY_PREFIX, EEF_IN_VIEW, EEF_PIXEL, EEF_POS, camera_label_key, image_key
from rtcn.data.index import read_index
from rtcn.data.locate import dataset_repo_id, read_collection
from rtcn.eval.embedding_metrics import alignment_error, nn_kendall_tau
from rtcn.policies.tcn import TCNConfig, TCNPolicy
from rtcn.runs.checkpoint import training_episodes

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "learning.md"
FIGURES = REPO / "docs" / "figures"
EVAL_SPLIT = 0.1  # what the recipes pass to lerobot-train: the last 10% of each arm's episodes held out


@dataclass
class Variant:
    """One training set-up: TCNConfig overrides plus how batches are drawn."""

    name: str
    axis: str
    change: str  # what differs from the stage's base, in words
    overrides: dict = field(default_factory=dict)
    batch: int = 32  # moments per step (each with its delta frames, every camera)
    offsets: list[int] | None = None  # frame offsets per moment; None: the config's frame_offsets
    exclude_robot: str | None = None  # leave-one-robot-out: never trained on (TCN nor regression)
    only_robots: tuple[str, ...] | None = None  # train on these arms' episodes alone (with exclude_robot: held out)
    unlabelled_robot: str | None = None  # in the TCN loss, but never regressed
    label_fraction: float | None = None  # regress only this share of each arm's training episodes
    labelled_only: bool = False  # with label_fraction: sample only the labelled episodes (supervised baseline)
    own_dataset: bool = False  # trains and evaluates on the dataset given as --variant-roots NAME=DIR
    # With own_dataset and exclude_robot: the left-out arm is watched in the main dataset (--root), so a variant
    # trained on other arms (e.g. procedural ones) is scored on the very episodes the other rows are
    unseen_from_root: bool = False
    # Also read the held-out episodes of this dataset ("root", or a variant's --variant-roots DIR) with the
    # trained policy: the same plan and seed rendered another way
    also_reads: str | None = None


SUPERVISED = {"tcn_weight": 0.0}
STACK = [0, -1, 1, -2, 2, -3, 3]
SCREEN = [
    Variant("base", "-", "package defaults, regression only", SUPERVISED),
    Variant("fusion-mean", "view fusion", "per-camera head, predictions averaged", SUPERVISED | {"fusion": "mean"}),
    Variant("no-view-dropout", "view fusion", "concat head, no view dropout", SUPERVISED | {"view_dropout": 0.0}),
    Variant("norm-none", "encoder", "no normalisation layers", SUPERVISED | {"conv_norm": "none"}),
    Variant("norm-group", "encoder", "GroupNorm instead of BatchNorm", SUPERVISED | {"conv_norm": "group"}),
    Variant("width-16", "encoder", "widths 16-16-32-32", SUPERVISED | {"conv_channels": 16}),
    Variant("width-48", "encoder", "widths 48-48-96-96", SUPERVISED | {"conv_channels": 48}),
    Variant("batch-8", "batch", "8 moments per step", SUPERVISED, batch=8),
    Variant("batch-64", "batch", "64 moments per step", SUPERVISED, batch=64),
    Variant("lr-1e-3", "optimiser", "learning rate 1e-3", SUPERVISED | {"optimizer_lr": 1e-3}),
    Variant("lr-constant", "optimiser", "constant learning rate", SUPERVISED | {"scheduler": "constant"}),
    Variant("aug-none", "augmentation", "no augmentation", SUPERVISED | {"augment": False}),
    Variant(
        "aug-strong", "augmentation", "shift 4 px, jitter 0.4", SUPERVISED | {"shift_pixels": 4, "color_jitter": 0.4}
    ),
    Variant("size-96", "image size", "encoder input 96 px", SUPERVISED | {"image_size": 96}),
    Variant("size-128", "image size", "encoder input 128 px", SUPERVISED | {"image_size": 128}),
    Variant("stack-7", "sample layout", "5 moments x 7 neighbouring frames", SUPERVISED, batch=5, offsets=STACK),
]
LEFT_OUT = "Jaco"
# Each loss at the batch that gives about the same images per step (the triplet layout loads 7 frames per
# moment and camera, mv_triplet 3, n-pairs and regression 1).
SEED_WEIGHT = {"tcn_weight": 0.4}  # the seed's weight of the TCN term
TRIPLET = SEED_WEIGHT | {"tcn_loss": "triplet"}
NPAIRS_SEED = SEED_WEIGHT | {"tcn_loss": "npairs"}
NPAIRS_SHUFFLED = NPAIRS_SEED | {"shuffle_channels": True}
TCN = [
    Variant("supervised", "loss", "regression only, 32 moments", SUPERVISED),
    Variant("triplet", "loss", "single-view triplet, 8 moments x 7 frames", TRIPLET, batch=8),
    Variant(
        "mv_triplet",
        "loss",
        "multi-view triplet, 16 moments x 3 frames",
        SEED_WEIGHT | {"tcn_loss": "mv_triplet"},
        batch=16,
    ),
    Variant("npairs", "loss", "multi-view n-pairs, 32 moments", NPAIRS_SEED),
    Variant("npairs-shuffled", "loss", "n-pairs with colour channels shuffled per image", NPAIRS_SHUFFLED),
    Variant("loro-supervised", "leave Jaco out", "regression only, Jaco unseen", SUPERVISED, exclude_robot=LEFT_OUT),
    Variant(
        "loro-triplet-unlabelled",
        "leave Jaco out",
        "triplet on all arms, Jaco's videos unlabelled",
        TRIPLET,
        batch=8,
        unlabelled_robot=LEFT_OUT,
    ),
    Variant(
        "labels10-supervised",
        "10% labels",
        "regression on the labelled 10% only",
        SUPERVISED,
        label_fraction=0.1,
        labelled_only=True,
    ),
    Variant(
        "labels10-triplet", "10% labels", "triplet on all, regression on 10%", TRIPLET, batch=8, label_fraction=0.1
    ),
]
RANDOMIZATION = [
    Variant("none", "randomization", "no randomization (--randomize none)", SUPERVISED, own_dataset=True),
    Variant("colours", "randomization", "colours only (--randomize-parts colours)", SUPERVISED, own_dataset=True),
    Variant(
        "colours+lighting",
        "randomization",
        "colours and lighting (--randomize-parts colours lighting)",
        SUPERVISED,
        own_dataset=True,
    ),
    Variant("all", "randomization", "colours, lighting and camera jitter (the default)", SUPERVISED),
]
VIEW_COLOURS = [
    Variant("supervised", "colour draw", "regression only, one colour draw per frame (the default)", SUPERVISED),
    Variant("npairs", "colour draw", "multi-view n-pairs, one colour draw per frame", NPAIRS_SEED),
    Variant(
        "supervised-per-camera",
        "colour draw",
        "regression only, each camera its own draw (--randomize-parts colours-per-camera lighting camera)",
        SUPERVISED,
        own_dataset=True,
    ),
    Variant(
        "npairs-per-camera",
        "colour draw",
        "multi-view n-pairs, each camera its own draw",
        NPAIRS_SEED,
        own_dataset=True,
    ),
]
UNSEEN = "UR5e"  # the arm left out in stage unseen-arm: the one least like the others (6 joints)
THREE_ARMS = ("Panda", "IIWA", "Jaco")
TUNED_WEIGHT = {"tcn_weight": 0.1}
UNSEEN_ARM = [  # most telling first: the baseline, then the TCN verdict's pair, then the other levers
    Variant("five-arms", "arms", "regression only on the five other arms", SUPERVISED, exclude_robot=UNSEEN),
    Variant(
        "triplet-unlabelled",
        "tcn on unlabelled video",
        f"single-view triplet at the seed's weight 0.4 on all six arms, {UNSEEN}'s videos unlabelled",
        TRIPLET,
        batch=8,
        unlabelled_robot=UNSEEN,
    ),
    Variant(
        "triplet-unlabelled-w0.1",
        "tcn on unlabelled video",
        f"the same at weight 0.1, {UNSEEN}'s videos unlabelled",
        TUNED_WEIGHT | {"tcn_loss": "triplet"},
        batch=8,
        unlabelled_robot=UNSEEN,
    ),
    Variant(
        "three-arms",
        "arms",
        f"regression only on {', '.join(THREE_ARMS)}",
        SUPERVISED,
        exclude_robot=UNSEEN,
        only_robots=THREE_ARMS,
    ),
    Variant(
        "five-arms-shuffled",
        "appearance",
        "regression only on the five other arms, colour channels shuffled per image",
        SUPERVISED | {"shuffle_channels": True},
        exclude_robot=UNSEEN,
    ),
    Variant(
        "npairs-shuffled-unlabelled",
        "tcn on unlabelled video",
        f"multi-view n-pairs at 0.4, colour channels shuffled per image, {UNSEEN}'s videos unlabelled",
        NPAIRS_SHUFFLED,
        unlabelled_robot=UNSEEN,
    ),
    Variant(
        "five-arms-per-camera",
        "appearance",
        "regression only on the five other arms, each camera its own colour draw "
        "(--randomize-parts colours-per-camera lighting camera)",
        SUPERVISED,
        exclude_robot=UNSEEN,
        own_dataset=True,
    ),
    Variant(
        "npairs-per-camera-unlabelled",
        "tcn on unlabelled video",
        f"multi-view n-pairs at 0.4, each camera its own colour draw, {UNSEEN}'s videos unlabelled",
        NPAIRS_SEED,
        unlabelled_robot=UNSEEN,
        own_dataset=True,
    ),
    Variant(
        "npairs-per-camera-unlabelled-w0.1",
        "tcn on unlabelled video",
        f"the same at weight 0.1, {UNSEEN}'s videos unlabelled",
        TUNED_WEIGHT | {"tcn_loss": "npairs"},
        unlabelled_robot=UNSEEN,
        own_dataset=True,
    ),
    Variant(
        "five-arms-textures",
        "appearance",
        "regression only on the five other arms, textures and materials randomized too "
        "(--randomize-parts colours lighting camera textures)",
        SUPERVISED,
        exclude_robot=UNSEEN,
        own_dataset=True,
    ),
    Variant(
        "five-arms-silhouette",
        "appearance",
        "regression only on the five other arms, every arm drawn as its segmentation mask "
        "(--robot-appearance silhouette)",
        SUPERVISED,
        exclude_robot=UNSEEN,
        own_dataset=True,
    ),
    Variant(
        "five-arms-mixed-grippers",
        "arms",
        "regression only on the five other arms, every episode with a gripper drawn from the six arms' own "
        "(--grippers mixed)",
        SUPERVISED,
        exclude_robot=UNSEEN,
        own_dataset=True,
    ),
    Variant(
        "five-arms-keypoints-4",
        "keypoints",
        "regression only on the five other arms, 4 soft-argmax keypoints per camera instead of 64",
        SUPERVISED | {"conv_keypoints": 4},
        exclude_robot=UNSEEN,
    ),
    Variant(
        "five-arms-keypoints-16",
        "keypoints",
        "regression only on the five other arms, 16 soft-argmax keypoints per camera instead of 64",
        SUPERVISED | {"conv_keypoints": 16},
        exclude_robot=UNSEEN,
    ),
    Variant(
        "five-arms-keypoints-16-shuffled",
        "combined",
        "regression only on the five other arms, 16 keypoints, colour channels shuffled per image",
        SUPERVISED | {"conv_keypoints": 16, "shuffle_channels": True},
        exclude_robot=UNSEEN,
    ),
    Variant(
        "npairs-shuffled-unlabelled-keypoints-16",
        "combined",
        f"multi-view n-pairs at 0.4, 16 keypoints, colour channels shuffled per image, {UNSEEN}'s videos unlabelled",
        NPAIRS_SHUFFLED | {"conv_keypoints": 16},
        unlabelled_robot=UNSEEN,
    ),
]
DILATED = {"conv_dilation": 2}
KEYPOINT = {"reader": "keypoint"}
READER = [
    Variant(
        "regression",
        "reader",
        f"today's regressor on the five arms other than {UNSEEN}",
        SUPERVISED,
        exclude_robot=UNSEEN,
    ),
    Variant(
        "regression-dilated",
        "reader",
        "the same, conv layers 2-4 dilated by 2",
        SUPERVISED | DILATED,
        exclude_robot=UNSEEN,
    ),
    Variant(
        "keypoint",
        "reader",
        "keypoint reader: heatmaps triangulated through the recorded cameras",
        SUPERVISED | KEYPOINT,
        exclude_robot=UNSEEN,
    ),
    Variant(
        "regression-scaled",
        "training arms",
        "today's regressor on procedural arms: the five others, every episode's links rescaled (--embodiment scaled)",
        SUPERVISED,
        exclude_robot=UNSEEN,
        own_dataset=True,
        unseen_from_root=True,
    ),
    Variant(
        "keypoint-scaled",
        "training arms",
        "the keypoint reader on the same procedural arms",
        SUPERVISED | KEYPOINT,
        exclude_robot=UNSEEN,
        own_dataset=True,
        unseen_from_root=True,
    ),
    Variant(
        "keypoint-dilated",
        "reader",
        "the keypoint reader on the dilated trunk",
        SUPERVISED | KEYPOINT | DILATED,
        exclude_robot=UNSEEN,
    ),
]
TCN_KEYPOINT = [  # item 6 of issue 27: the time-contrastive verdict in the best set-up of stage `reader`
    Variant(
        "keypoint",
        "loss",
        f"the keypoint reader, regression only, on the five arms other than {UNSEEN}",
        SUPERVISED | KEYPOINT,
        exclude_robot=UNSEEN,
    ),
    Variant(
        "keypoint-triplet-unlabelled",
        "tcn on unlabelled video",
        f"the same with single-view triplet at the seed's weight 0.4 on all six arms, {UNSEEN}'s videos unlabelled",
        TRIPLET | KEYPOINT,
        batch=8,
        unlabelled_robot=UNSEEN,
    ),
    Variant(
        "keypoint-triplet-unlabelled-w0.1",
        "tcn on unlabelled video",
        f"the same at weight 0.1, {UNSEEN}'s videos unlabelled",
        TUNED_WEIGHT | {"tcn_loss": "triplet"} | KEYPOINT,
        batch=8,
        unlabelled_robot=UNSEEN,
    ),
    Variant(
        "keypoint-npairs-shuffled-unlabelled",
        "tcn on unlabelled video",
        f"multi-view n-pairs at 0.4, colour channels shuffled per image, {UNSEEN}'s videos unlabelled",
        NPAIRS_SHUFFLED | KEYPOINT,
        unlabelled_robot=UNSEEN,
    ),
]
MESHES = [
    Variant(
        "keypoint-full",
        "meshes",
        "the keypoint reader trained on robosuite's full meshes (--root)",
        SUPERVISED | KEYPOINT,
        also_reads="keypoint-simplified",
    ),
    Variant(
        "keypoint-simplified",
        "meshes",
        "the same, trained on the simplified meshes (--mesh-detail simplified)",
        SUPERVISED | KEYPOINT,
        own_dataset=True,
        also_reads="root",
    ),
]
STAGES = {
    "screen": SCREEN,
    "tcn": TCN,
    "randomization": RANDOMIZATION,
    "colours-per-camera": VIEW_COLOURS,
    "unseen-arm": UNSEEN_ARM,
    "reader": READER,
    "tcn-keypoint": TCN_KEYPOINT,
    "meshes": MESHES,
}
STAGE_NOTES = {  # what a stage's data sentence does not say
    "meshes": "The data above is drawn from robosuite's full meshes; `keypoint-simplified` trains and is held out "
    "on a collection of the same plan and seed drawn from the simplified meshes (`--variant-roots`): the same "
    "motions, cameras and colours, frame for frame, other renders.",
    "tcn-keypoint": f"Every row watches the same held-out {UNSEEN} episodes; the `tcn on unlabelled video` rows "
    f"also train the time-contrastive term on {UNSEEN}'s training episodes, never its labels, and their seen-arm "
    "column is the five labelled arms' held-out episodes.",
    "reader": f"Every row leaves {UNSEEN} out of training and watches the same held-out {UNSEEN} episodes of the "
    "dataset above. The `training arms` rows train on their own collection (`--variant-roots`: the other five arms "
    "with `--embodiment scaled`, the same plan and seed), and their seen-arm column is that collection's held-out "
    "procedural arms.",
    "randomization": "The data above is the `all` variant's; each other variant trains and is held out on its own "
    "dataset (`--variant-roots`), collected with the same plan and seed, so the same motions and the same "
    "baseline, and only the randomization of its row.",
    "colours-per-camera": "The data above is the default collection's (one colour draw per frame, seen by both "
    "cameras); the `-per-camera` variants train and are held out on a dataset collected with the same plan and "
    "seed and `--randomize-parts colours-per-camera lighting camera` (`--variant-roots`), so the same motions.",
}


@dataclass
class StudyData:
    """Every frame of a dataset in memory: images per camera (N, 3, H, W) uint8 and per-frame labels."""

    images: dict[str, torch.Tensor]
    eef: torch.Tensor  # (N, 3) metres
    episode: torch.Tensor  # (N,) episode index of each frame
    starts: dict[int, int]  # episode -> first frame row
    lengths: dict[int, int]
    robots: dict[int, str]
    train: list[int]  # episodes lerobot-train with eval_split 0.1 learns from
    held_out: list[int]
    stats: dict  # the dataset's own stats (what lerobot-train normalises with)
    features: dict
    collection: dict
    # `observation.cameras.<cam>.<label>` -> (N, n): the recorded camera labels (empty for older datasets)
    camera_labels: dict[str, torch.Tensor] = field(default_factory=dict)


def load_study_data(root: Path, cache: Path, exclude: list[int] = ()) -> StudyData:
    """Decode every episode but `exclude` once through rtcn's episode reader; cache the arrays as .npz."""
    index = read_index(root)
    episodes = [ep for ep in range(len(index.robots)) if ep not in index.check_episodes(list(exclude))]
    meta = LeRobotDatasetMetadata(dataset_repo_id(root), root=root)
    if cache.exists():
        arrays = dict(np.load(cache))
    else:
        parts: dict[str, list[np.ndarray]] = {}
        reader = EpisodeReader(index)
        for ep in tqdm(episodes, desc="decode episodes", unit="ep"):
            episode = reader.read(ep)
            for cam, frames in episode.images.items():
                parts.setdefault(cam, []).append(frames)
            parts.setdefault("eef", []).append(episode.eef_pos.astype(np.float32))
            for key, values in episode.camera_labels.items():
                parts.setdefault(key, []).append(values.astype(np.float32))
            parts.setdefault("episode", []).append(np.full(len(episode), ep))
        arrays = {key: np.concatenate(value) for key, value in parts.items()}
        cache.parent.mkdir(parents=True, exist_ok=True)
        np.savez(cache, **arrays)
    episode = torch.from_numpy(arrays["episode"])
    starts = {int(ep): int((episode == ep).nonzero()[0]) for ep in episode.unique()}
    lengths = {int(ep): int((episode == ep).sum()) for ep in episode.unique()}
    if sorted(starts) != sorted(episodes):
        raise SystemExit(f"cache {cache} holds other episodes than asked for; delete it or pass the same --exclude")
    train = sorted(training_episodes({"episodes": episodes, "eval_split": EVAL_SPLIT}, index))
    return StudyData(
        images={cam: torch.from_numpy(arrays[cam]).permute(0, 3, 1, 2).contiguous() for cam in index.cameras},
        eef=torch.from_numpy(arrays["eef"]),
        episode=episode,
        starts=starts,
        lengths=lengths,
        robots=dict(enumerate(index.robots)),
        train=train,
        held_out=[ep for ep in episodes if ep not in set(train)],
        stats=meta.stats,
        features=meta.features,
        collection=read_collection(root) or {},
        camera_labels={k: torch.from_numpy(v) for k, v in arrays.items() if k.startswith(CAMERA_KEY_PREFIX)},
    )


def make_policy(data: StudyData, overrides: dict, label_episodes: list[int] | None) -> TCNPolicy:
    features = dataset_to_policy_features(data.features)
    config = TCNConfig(device="cpu", input_features=features, label_episodes=label_episodes, **overrides)
    return TCNPolicy(config, dataset_stats=data.stats)


def labelled_episodes(data: StudyData, episodes: list[int], fraction: float) -> list[int]:
    """The first ceil(fraction * n) training episodes of each arm."""
    by_robot: dict[str, list[int]] = {}
    for ep in episodes:
        by_robot.setdefault(data.robots[ep], []).append(ep)
    return sorted(ep for eps in by_robot.values() for ep in eps[: math.ceil(len(eps) * fraction)])


class BatchSampler:
    """Draws training batches shaped like lerobot-train's: delta frames clamped to the episode, with pads."""

    def __init__(self, data: StudyData, episodes: list[int], offsets: list[int], seed: int):
        self.data, self.offsets = data, torch.tensor(offsets)
        self.rows = torch.cat([torch.arange(data.starts[ep], data.starts[ep] + data.lengths[ep]) for ep in episodes])
        self.generator = torch.Generator().manual_seed(seed)
        mean, std = (torch.as_tensor(np.asarray(data.stats[EEF_POS][k]), dtype=torch.float32) for k in ("mean", "std"))
        self.eef_norm = (data.eef - mean) / std

    def __call__(self, batch_size: int) -> dict[str, torch.Tensor]:
        anchors = self.rows[torch.randint(len(self.rows), (batch_size,), generator=self.generator)]
        episode = self.data.episode[anchors]
        start = torch.tensor([self.data.starts[int(e)] for e in episode])
        end = start + torch.tensor([self.data.lengths[int(e)] for e in episode]) - 1
        wanted = anchors[:, None] + self.offsets[None]
        rows = torch.maximum(torch.minimum(wanted, end[:, None]), start[:, None])
        batch = {image_key(cam): frames[rows].float() / 255.0 for cam, frames in self.data.images.items()}
        batch[EEF_POS] = self.eef_norm[rows]
        batch |= {key: values[rows] for key, values in self.data.camera_labels.items()}
        batch[f"{EEF_POS}_is_pad"] = rows != wanted
        batch["episode_index"] = episode
        return batch


@torch.no_grad()
def evaluate(policy: TCNPolicy, data: StudyData, episodes: list[int], final: bool = False) -> dict:
    """Held-out end-effector errors (cm): all cameras fused and each camera alone; embedding alignment; for the
    keypoint reader, each camera's median pixel error where the gripper is in view.

    Points on the learning curve use every 4th held-out frame (cheap); the `final` one uses all.
    """
    policy.eval()
    rows = torch.cat([torch.arange(data.starts[ep], data.starts[ep] + data.lengths[ep]) for ep in episodes])
    rows = rows if final else rows[::4]
    truth = data.eef[rows]
    cams = list(data.images)
    views = {"fused": cams} | ({cam: [cam] for cam in cams} if final else {})
    keypoint = policy.config.reader == "keypoint"
    out: dict = {}
    for name, keep in views.items():
        preds, pixels = [], []
        for chunk in rows.split(256):
            batch = {image_key(cam): data.images[cam][chunk].float() / 255.0 for cam in keep}
            batch |= {key: values[chunk] for key, values in data.camera_labels.items()}
            if keypoint:
                xyz, read = policy.read_keypoints(batch)
                preds.append(xyz)
                pixels.append(read)
            else:
                preds.append(policy.predict_targets(batch)[:, :3])
        err = (torch.cat(preds) - truth).norm(dim=-1).numpy() * 100.0
        out[name] = {"median": float(np.median(err)), "mean": float(err.mean()), "p95": float(np.percentile(err, 95))}
        if keypoint and final and name == "fused":
            out["pixel_median_px"] = {}
            for cam in cams:
                read = torch.cat([p[cam] for p in pixels])
                shown = data.camera_labels[camera_label_key(cam, EEF_IN_VIEW)][rows, 0] > 0.5
                dist = (read - data.camera_labels[camera_label_key(cam, EEF_PIXEL)][rows]).norm(dim=-1)[shown]
                out["pixel_median_px"][cam] = float(dist.median())
    if final and len(cams) >= 2:
        align, tau = [], []
        for ep in episodes:
            ep_rows = slice(data.starts[ep], data.starts[ep] + data.lengths[ep])
            a, b = (policy.embed(data.images[cam][ep_rows].float() / 255.0).numpy() for cam in cams[:2])
            align.append(alignment_error(a, b))
            tau.append(nn_kendall_tau(a, b))
        out["cross_camera"] = {"alignment_error": float(np.mean(align)), "kendall_tau": float(np.mean(tau))}
    policy.train()
    return out


def mean_position_baseline(
    data: StudyData, train: list[int], held_out: list[int], watched: StudyData | None = None
) -> float:
    """Median error (cm) of predicting the training frames' mean position for every held-out frame (of
    `watched`, default `data`)."""
    watched = watched or data
    train_rows = torch.cat([torch.arange(data.starts[e], data.starts[e] + data.lengths[e]) for e in train])
    rows = torch.cat([torch.arange(watched.starts[e], watched.starts[e] + watched.lengths[e]) for e in held_out])
    err = (watched.eef[rows] - data.eef[train_rows].mean(0)).norm(dim=-1) * 100.0
    return float(err.median())


def run_variant(
    data: StudyData,
    variant: Variant,
    budget_s: float,
    n_evals: int,
    seed: int,
    unseen: StudyData | None = None,
    other: StudyData | None = None,
    fixed_steps: int | None = None,
) -> tuple[dict, TCNPolicy]:
    """Train one variant for `budget_s` seconds of optimisation (evaluation time excluded), or `fixed_steps`
    steps where given; its results and the trained policy. `unseen`: the dataset the left-out arm is watched in (default: `data`); `other`: a
    dataset whose held-out episodes the trained policy also reads (Variant.also_reads)."""
    torch.manual_seed(seed)
    train = [ep for ep in data.train if data.robots[ep] != variant.exclude_robot]
    if variant.only_robots is not None:
        train = [ep for ep in train if data.robots[ep] in variant.only_robots]
    label_episodes = None
    if variant.unlabelled_robot is not None:
        label_episodes = [ep for ep in train if data.robots[ep] != variant.unlabelled_robot]
    if variant.label_fraction is not None:
        label_episodes = labelled_episodes(data, train, variant.label_fraction)
        if variant.labelled_only:
            train, label_episodes = label_episodes, None
    policy = make_policy(data, variant.overrides, label_episodes)
    config = policy.config
    offsets = variant.offsets or config.frame_offsets
    sample = BatchSampler(data, train, offsets, seed)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    watched = unseen or data
    held_out = watched.held_out
    if variant.exclude_robot or variant.unlabelled_robot:
        held_out = [
            ep for ep in watched.held_out if watched.robots[ep] == (variant.exclude_robot or variant.unlabelled_robot)
        ]

    def step() -> float:
        t0 = time.perf_counter()
        loss, _ = policy.forward(sample(variant.batch))
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0)  # lerobot-train's default grad_clip_norm
        optimizer.step()
        if scheduler is not None:
            scheduler.step()
        return time.perf_counter() - t0

    policy.train()
    scheduler = None
    probe = [step() for _ in range(4)]  # the first steps pay for allocation; time the later ones
    steps = fixed_steps or max(10, int(budget_s / float(np.mean(probe[1:]))))
    policy = make_policy(data, variant.overrides, label_episodes)  # fresh weights for the timed run
    torch.manual_seed(seed)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    scheduler_cfg = policy.config.get_scheduler_preset()
    scheduler = scheduler_cfg.build(optimizer, steps) if scheduler_cfg is not None else None
    policy.train()
    eval_at = set(np.unique(np.geomspace(max(1, steps // 50), steps, n_evals).round().astype(int)).tolist())
    images_per_step = variant.batch * len(offsets) * len(data.images)
    curve, wall = [], 0.0
    for i in tqdm(range(1, steps + 1), desc=variant.name, unit="step", leave=False):
        wall += step()
        if i in eval_at:
            metrics = evaluate(policy, watched, held_out)
            curve.append({"step": i, "images": i * images_per_step, "wall_s": wall, **metrics["fused"]})
    final = evaluate(policy, watched, held_out, final=True)
    left_out = variant.exclude_robot or variant.unlabelled_robot
    if left_out:  # the same policy on its labelled arms' held-out episodes
        seen = [ep for ep in data.held_out if data.robots[ep] != left_out]
        final["seen"] = evaluate(policy, data, seen, final=True)["fused"]
    if other is not None:
        final["other_renders"] = evaluate(policy, other, held_out, final=True)["fused"]
    return {
        "variant": asdict(variant),
        "steps": steps,
        "images_per_step": images_per_step,
        "wall_s": wall,
        "held_out_episodes": held_out,
        "baseline_median_cm": mean_position_baseline(data, train, held_out, watched),
        "final": final,
        "curve": curve,
        "parameters": sum(p.numel() for p in policy.parameters()),
    }, policy


@torch.no_grad()
def keypoint_figure(policy: TCNPolicy, data: StudyData, episodes: list[int], title: str, path: Path) -> None:
    """Where the keypoint reader's heatmap lands (red cross) beside the recorded gripper pixel (green circle), on
    evenly spaced frames of `episodes`, every camera: the picture of where it fails."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    policy.eval()
    rows = torch.cat([torch.arange(data.starts[ep], data.starts[ep] + data.lengths[ep]) for ep in episodes])
    rows = rows[torch.linspace(0, len(rows) - 1, 6).round().long()]
    cams = list(data.images)
    batch = {image_key(cam): data.images[cam][rows].float() / 255.0 for cam in cams}
    batch |= {key: values[rows] for key, values in data.camera_labels.items()}
    _, read = policy.read_keypoints(batch)
    fig, axes = plt.subplots(len(cams), len(rows), figsize=(2.2 * len(rows), 2.3 * len(cams)), squeeze=False)
    for i, cam in enumerate(cams):
        true = data.camera_labels[camera_label_key(cam, EEF_PIXEL)][rows]
        for j in range(len(rows)):
            ax = axes[i, j]
            ax.imshow(
                data.images[cam][rows[j]].permute(1, 2, 0).numpy(),
                extent=(0, data.images[cam].shape[-1], data.images[cam].shape[-2], 0),
            )
            ax.plot(*true[j].tolist(), "o", mfc="none", mec="lime", ms=9, mew=1.5)
            ax.plot(*read[cam][j].tolist(), "x", color="red", ms=8, mew=1.5)
            error = float((read[cam][j] - true[j]).norm())
            ax.set_title(f"{cam}, frame {int(rows[j])}: {error:.1f} px", fontsize=7)
            ax.axis("off")
    fig.suptitle(f"{title}: recorded gripper pixel (green) and the keypoint reader's (red)", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    policy.train()


def plot_stage(stage: str, results: list[dict], baseline: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 5), sharey=True)
    for res in results:
        curve = res["curve"]
        for ax, x in zip(axes, ("images", "wall_s"), strict=True):
            ax.plot([c[x] for c in curve], [c["median"] for c in curve], marker=".", label=res["variant"]["name"])
    for ax, label in zip(axes, ("images seen (frames x cameras)", "training wall time (s), 2 CPU cores"), strict=True):
        ax.axhline(baseline, color="k", linestyle="--", linewidth=1, label="mean position")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("held-out median end-effector error (cm)")
    axes[1].legend(fontsize=7, ncol=2)
    fig.suptitle(f"learning study, stage '{stage}'")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(x: float) -> str:
    return f"{x:.2f}" if x < 10 else f"{x:.1f}"


def _seen_cells(final: dict) -> str:
    if "seen" not in final:
        return " - | - |"
    return f" {_fmt(final['seen']['median'])} | {final['fused']['median'] / final['seen']['median']:.2f} |"


def stage_section(stage: str, results: list[dict], data: StudyData, command: str, budget: str) -> str:
    """The Markdown this script owns in docs/learning.md for `stage`."""
    col = data.collection
    cams = list(data.images)
    baseline = mean_position_baseline(data, data.train, data.held_out)
    commands = list(dict.fromkeys(r.get("command", command) for r in results))
    seen_col = any("seen" in r["final"] for r in results)
    pixel_cams = cams if any("pixel_median_px" in r["final"] for r in results) else []
    lines = [
        *(f"Command: `{c}`" + ("" if len(commands) == 1 else "  ") for c in commands),
        "",
        f"Run {datetime.now(UTC):%Y-%m-%d %H:%M} UTC on {platform.machine()} with {os.cpu_count()} CPU cores, "
        f"torch {torch.__version__} on {torch.get_num_threads()} threads. Data: {len(data.train) + len(data.held_out)} episodes "
        f"of {col.get('episodes_per_robot', '?')} recorded per arm of {', '.join(col.get('robots', []))}, "
        f"{col.get('frames', '?')} frames, {col.get('image_size', '?')} px, cameras {', '.join(cams)}, "
        f"randomization {col.get('randomize', '?')}, seed {col.get('seed', '?')}); held out: the last "
        f"{EVAL_SPLIT:.0%} of each arm's episodes ({len(data.held_out)} episodes, as lerobot-train's eval split). "
        f"Each variant trains for {budget} with batches drawn like "
        f"lerobot-train's. Mean-position baseline on the held-out frames: median {_fmt(baseline)} cm."
        + (f" {STAGE_NOTES[stage]}" if stage in STAGE_NOTES else ""),
        "",
        f"![learning curves](figures/learning_{stage}.png)",
        "",
        "| variant | axis | change | steps | images seen | held-out median (cm) | mean (cm) | p95 (cm) | "
        + " | ".join(f"{cam} only median (cm)" for cam in cams)
        + " | cross-camera alignment error | cross-camera Kendall's tau | held-out set | baseline (cm) |"
        + (" seen arms' held-out median (cm) | unseen / seen |" if seen_col else "")
        + "".join(f" {cam} pixel error, median (px) |" for cam in pixel_cams),
        "|" + "---|" * (12 + len(cams) + 2 * seen_col + len(pixel_cams)),
    ]
    for res in sorted(results, key=lambda r: (r["variant"]["axis"] != "-", r["final"]["fused"]["median"])):
        v, f = res["variant"], res["final"]
        cross = f.get("cross_camera", {})
        held = v["exclude_robot"] or v["unlabelled_robot"]
        lines.append(
            f"| {v['name']} | {v['axis']} | {v['change']} | {res['steps']} | {res['steps'] * res['images_per_step']} | "
            f"**{_fmt(f['fused']['median'])}** | {_fmt(f['fused']['mean'])} | {_fmt(f['fused']['p95'])} | "
            + " | ".join(_fmt(f[cam]["median"]) for cam in cams)
            + f" | {cross.get('alignment_error', float('nan')):.3f} | {cross.get('kendall_tau', float('nan')):.3f} | "
            f"{held + ' held-out' if held else 'all arms held-out'} | {_fmt(res['baseline_median_cm'])} |"
            + (_seen_cells(f) if seen_col else "")
            + "".join(
                f" {_fmt(f['pixel_median_px'][cam])} |" if "pixel_median_px" in f else " - |" for cam in pixel_cams
            )
        )
    if seen_col:  # the left-out arm against the same policy's own arms, row by row
        lines += ["", "Left-out arm against seen arms (held-out medians):"]
        for res in sorted(results, key=lambda r: r["final"]["fused"]["median"]):
            f = res["final"]
            if "seen" in f:
                lines.append(
                    f"- {res['variant']['name']}: {_fmt(f['fused']['median'])} cm unseen, "
                    f"{_fmt(f['seen']['median'])} cm seen, {f['fused']['median'] / f['seen']['median']:.2f}x"
                    + (
                        "; pixels " + ", ".join(f"{cam} {f['pixel_median_px'][cam]:.2f} px" for cam in cams)
                        if "pixel_median_px" in f
                        else ""
                    )
                )
    if any("other_renders" in r["final"] for r in results):  # the same policy on the other renders, row by row
        lines += ["", "Each policy on the other renders of its own held-out episodes (medians):"]
        for res in results:
            f = res["final"]
            if "other_renders" in f:
                change = f["other_renders"]["median"] / f["fused"]["median"] - 1
                lines.append(
                    f"- {res['variant']['name']}: {_fmt(f['fused']['median'])} cm on its own renders, "
                    f"{_fmt(f['other_renders']['median'])} cm on the other's, {change:+.1%}"
                )
    lines += tcn_verdict(results)
    best = min(results, key=lambda r: r["final"]["fused"]["median"])
    lines += [
        "",
        f"Lowest held-out median: **{best['variant']['name']}**, {_fmt(best['final']['fused']['median'])} cm "
        f"after {best['steps']} steps ({best['wall_s'] / 60:.1f} min), against {_fmt(best['baseline_median_cm'])} cm "
        f"for the mean position ({best['baseline_median_cm'] / best['final']['fused']['median']:.1f}x lower).",
    ]
    return "\n".join(lines)


TCN_SHIP_DROP = 0.2  # the time-contrastive term ships if it lowers the unseen arm's error by this share (issue 27)


def _lower(drop: float) -> str:
    return f"{abs(drop):.0%} {'lower' if drop >= 0 else 'higher'}"


def tcn_verdict(results: list[dict]) -> list[str]:
    """Each variant with the time-contrastive term on unlabelled video against its stage's regression-only
    twin (the variant whose name the TCN one starts with), on the left-out arm's median and mean, and whether
    the best of them clears the shipping bar."""
    by_name = {r["variant"]["name"]: r for r in results}
    pairs = []
    for res in results:
        name = res["variant"]["name"]
        base = max(
            (b for b in by_name if name.startswith(b + "-") and by_name[b]["variant"]["unlabelled_robot"] is None),
            key=len,
            default=None,
        )
        if res["variant"]["unlabelled_robot"] is not None and base is not None:
            pairs.append((res, by_name[base]))
    if not pairs:
        return []
    lines = ["", "The time-contrastive term on the left-out arm's unlabelled video, against regression alone:"]
    drops = []
    for res, base in pairs:
        f, b = res["final"], base["final"]
        drop = {stat: 1 - f["fused"][stat] / b["fused"][stat] for stat in ("median", "mean")}
        drops.append((drop["median"], res["variant"]["name"]))
        seen = (
            f"; seen arms' median {_lower(1 - f['seen']['median'] / b['seen']['median'])}"
            if "seen" in f and "seen" in b
            else ""
        )
        lines.append(
            f"- {res['variant']['name']} against {base['variant']['name']}: unseen median {_lower(drop['median'])} "
            f"({_fmt(f['fused']['median'])} against {_fmt(b['fused']['median'])} cm), mean {_lower(drop['mean'])}{seen}"
        )
    best_drop, best = max(drops)
    state = "ships" if best_drop >= TCN_SHIP_DROP else "does not ship"
    lines.append(
        f"- Goal: at least {TCN_SHIP_DROP:.0%} lower on the unseen median. Best: {best}, {_lower(best_drop)}: **{state}**."
    )
    return lines


def write_section(doc: Path, stage: str, body: str) -> None:
    """Replace this stage's section between its markers (appending it the first time)."""
    begin, end = f"<!-- BEGIN learning_study {stage} -->", f"<!-- END learning_study {stage} -->"
    text = doc.read_text() if doc.exists() else "# Learning study\n"
    block = f"{begin}\n{body}\n{end}"
    if begin in text:
        head, rest = text.split(begin, 1)
        text = head + block + rest.split(end, 1)[1]
    else:
        text = text.rstrip() + f"\n\n## Stage `{stage}`\n\n{block}\n"
    doc.write_text(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--root", type=Path, required=True, help="rtcn dataset (rtcn collect) with >= 10 episodes per arm"
    )
    parser.add_argument(
        "--variant-roots",
        nargs="+",
        default=[],
        metavar="NAME=DIR",
        help="the datasets of the variants that bring their own ("
        + "; ".join(
            f"stage {stage}: {', '.join(v.name for v in variants if v.own_dataset)}"
            for stage, variants in STAGES.items()
            if any(v.own_dataset for v in variants)
        )
        + ")",
    )
    parser.add_argument("--stage", choices=list(STAGES), required=True)
    parser.add_argument("--budget-s", type=float, default=150.0, help="optimisation seconds per variant")
    parser.add_argument(
        "--steps",
        type=int,
        default=None,
        help="train every variant this many steps instead (a comparison that must not depend on the machine's load)",
    )
    parser.add_argument("--evals", type=int, default=8, help="held-out evaluations per variant (log-spaced)")
    parser.add_argument("--only", nargs="+", default=None, metavar="NAME", help="run only these variants")
    parser.add_argument(
        "--exclude", type=int, nargs="+", default=[], metavar="EP", help="leave these episodes out (e.g. damaged ones)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--threads", type=int, default=2, help="torch threads (1 suffers less from other processes on the cores)"
    )
    parser.add_argument(
        "--rewrite", action="store_true", help="write the stage's section and figure again from the saved results"
    )
    parser.add_argument("--results-dir", type=Path, default=Path("outputs/learning_study"))
    parser.add_argument("--doc", type=Path, default=DOC, help="Markdown file whose stage section is rewritten")
    args = parser.parse_args()
    torch.set_num_threads(min(args.threads, os.cpu_count() or 1))
    variants = STAGES[args.stage]
    names = [v.name for v in variants]
    for name in args.only or []:
        if name not in names:
            parser.error(f"unknown variant {name!r} for stage {args.stage}; valid: {', '.join(names)}")
    roots = dict(spec.split("=", 1) for spec in args.variant_roots if "=" in spec)
    wanted = [v for v in variants if v.name in (args.only or names)]
    needed = [v.name for v in wanted if v.own_dataset] + [
        v.also_reads for v in wanted if v.also_reads not in (None, "root")
    ]
    missing = [name for name in dict.fromkeys(needed) if name not in roots]
    if missing or len(roots) != len(args.variant_roots):
        parser.error(f"stage {args.stage} needs --variant-roots NAME=DIR for {', '.join(missing) or 'each entry'}")

    def study_data(root: Path) -> StudyData:
        # Keyed by the whole path: the recipes name every dataset folder `dataset`.
        key = hashlib.sha1(str(root.resolve()).encode()).hexdigest()[:8]
        return load_study_data(root, args.results_dir / f"{root.name}-{key}_frames.npz", args.exclude)

    data = study_data(args.root)
    out = args.results_dir / args.stage
    out.mkdir(parents=True, exist_ok=True)
    command = shlex.join(["python", "benchmarks/learning_study.py", *sys.argv[1:]])
    for variant in variants:
        path = out / f"{variant.name}.json"
        if (args.only and variant.name not in args.only) or path.exists():
            continue
        own = study_data(Path(roots[variant.name])) if variant.own_dataset else data
        unseen = data if variant.unseen_from_root else None
        other = None
        if variant.also_reads is not None:
            other = data if variant.also_reads == "root" else study_data(Path(roots[variant.also_reads]))
        result, policy = run_variant(own, variant, args.budget_s, args.evals, args.seed, unseen, other, args.steps)
        result |= {"command": command, "collection": own.collection}
        if policy.config.reader == "keypoint":
            figure = args.doc.parent / "figures" / f"learning_{args.stage}_{variant.name}.png"
            watched = unseen or own
            keypoint_figure(policy, watched, result["held_out_episodes"], f"{variant.name}, held out", figure)
        path.write_text(json.dumps(result, indent=1))
        f = result["final"]["fused"]
        print(
            f"{variant.name}: held-out median {f['median']:.2f} cm, mean {f['mean']:.2f} cm ({result['steps']} steps)"
        )
        write_stage(args, variants, data, command)
    if args.rewrite:
        write_stage(args, variants, data, command)


def write_stage(args: argparse.Namespace, variants: list[Variant], data: StudyData, command: str) -> None:
    """The stage's figure and docs section from every variant's saved results."""
    out = args.results_dir / args.stage
    results = [json.loads((out / f"{v.name}.json").read_text()) for v in variants if (out / f"{v.name}.json").exists()]
    # The mean position on the variants' own held-out frames where they share them (a left-out arm's)
    shared = len({tuple(r["held_out_episodes"]) for r in results}) == 1
    plot_stage(
        args.stage,
        results,
        results[0]["baseline_median_cm"] if shared else mean_position_baseline(data, data.train, data.held_out),
        args.doc.parent / "figures" / f"learning_{args.stage}.png",
    )
    budget = f"{args.steps} steps" if args.steps else f"{args.budget_s:.0f} s of optimisation (evaluations excluded)"
    write_section(args.doc, args.stage, stage_section(args.stage, results, data, command, budget))


if __name__ == "__main__":
    main()
