"""The lerobot-train output layout, and the one resolver from a checkpoint spec to its files.

lerobot-train 0.6.1 writes `OUTPUT_DIR/checkpoints/<step>/pretrained_model/` (config.json, weights, the
processors and train_config.json) with `checkpoints/last` pointing at the newest step; `rtcn train` adds
`OUTPUT_DIR/train.log`; `rtcn push-policy` uploads the pretrained_model files to a Hub model repo's root.
A spec is any of: a pretrained_model folder, a step folder, a run folder, or a Hub repo id USER/NAME
(downloaded into the Hugging Face cache; offline, the cached copy is used). A run folder means the
checkpoint `rtcn best-checkpoint` selected when the run has its `best_checkpoint.json`, else its last one.
"""

import json
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from huggingface_hub import snapshot_download
from lerobot.datasets.utils import EPISODES_DIR

from rtcn.data.features import ACTION, EEF_POS, STATE
from rtcn.data.index import DatasetIndex, read_index
from rtcn.data.locate import is_dataset
from rtcn.errors import DamagedFileError, RtcnError, read_json
from rtcn.hub_access import check_repo_id, hub_error, is_offline
from rtcn.policies.tcn.inference import CONFIG_FILE, MODEL_FILE, TCNRunner, checkpoint_fix, load_tcn

CHECKPOINTS_DIR = "checkpoints"
LAST = "last"
PRETRAINED_DIR = "pretrained_model"
TRAIN_CONFIG_FILE = "train_config.json"
LOG_FILE = "train.log"  # written by rtcn.runs.train next to checkpoints/
BEST_FILE = "best_checkpoint.json"  # written next to checkpoints/ by `rtcn best-checkpoint`
# How a checkpoint was chosen: named directly, a run folder's best_checkpoint.json, or its checkpoints/last.
GIVEN, BEST, LAST_STEP = "given", "best_checkpoint.json", "checkpoints/last"


@dataclass(frozen=True)
class Checkpoint:
    """Where a checkpoint's files are, and what its training run left next to it."""

    path: Path  # the folder holding config.json (a pretrained_model folder, or a Hub snapshot)
    run_dir: Path | None  # the lerobot-train OUTPUT_DIR it sits in; None for a Hub download or a loose folder
    step: int | None = None  # the training step it was saved at (its checkpoints/<step> folder); None if unknown
    selected_by: str = GIVEN  # GIVEN, BEST or LAST_STEP

    @cached_property
    def train_config(self) -> dict[str, Any]:
        """lerobot-train's saved TrainPipelineConfig ({} when the checkpoint has none), read once: an eval asks
        for it for the training split, the policy record and the mean-position baseline's account."""
        path = self.path / TRAIN_CONFIG_FILE
        if not path.is_file():
            return {}
        config = read_json(path, checkpoint_fix(self.path))
        if not isinstance(config, dict):
            raise DamagedFileError(path, "is not a lerobot-train config (a JSON object)", checkpoint_fix(self.path))
        return config

    @property
    def train_log(self) -> Path | None:
        """The run's train.log, when the checkpoint sits in a run folder that has one."""
        log = self.run_dir / LOG_FILE if self.run_dir is not None else None
        return log if log is not None and log.is_file() else None

    @property
    def log_freq(self) -> int:
        return int(self.train_config.get("log_freq", 1))


def run_dir_of(pretrained: Path) -> Path | None:
    """OUTPUT_DIR of `OUTPUT_DIR/checkpoints/<step>/pretrained_model`, else None."""
    if pretrained.name == PRETRAINED_DIR and pretrained.parent.parent.name == CHECKPOINTS_DIR:
        return pretrained.parent.parent.parent
    return None


def step_of(pretrained: Path) -> int | None:
    """The step of `.../checkpoints/<step>/pretrained_model` (`last` is a link to the newest step), else None."""
    if run_dir_of(pretrained) is None:
        return None
    name = pretrained.parent.resolve().name
    return int(name) if name.isdigit() else None


def _best_of_run(run_dir: Path) -> Path | None:
    """The pretrained_model folder `best_checkpoint.json` selected, found by its step in this run folder
    (so a moved or copied run folder still resolves); None when the run has no such file."""
    scores = run_dir / BEST_FILE
    if not scores.is_file():
        return None
    try:
        step = int(json.loads(scores.read_text())["best"]["step"])
    except (ValueError, KeyError, TypeError) as err:
        raise RtcnError(f"{scores} is not a best-checkpoint file ({err}); rerun `rtcn best-checkpoint`") from err
    for found_step, pretrained in checkpoint_dirs(run_dir):
        if found_step == step:
            return pretrained
    raise RtcnError(f"{scores} selects step {step}, which {run_dir / CHECKPOINTS_DIR} no longer holds")


def _local(path: Path) -> Checkpoint | None:
    best = _best_of_run(path) if (path / CHECKPOINTS_DIR).is_dir() else None
    candidates = [(path, GIVEN), (path / PRETRAINED_DIR, GIVEN)]
    candidates += [(best, BEST)] if best is not None else [(path / CHECKPOINTS_DIR / LAST / PRETRAINED_DIR, LAST_STEP)]
    for candidate, how in candidates:
        if (candidate / CONFIG_FILE).is_file():
            candidate = (
                candidate.resolve() if candidate.is_symlink() else candidate
            )  # rtcn adapt's OUT/pretrained_model
            return Checkpoint(path=candidate, run_dir=run_dir_of(candidate), step=step_of(candidate), selected_by=how)
    return None


def _download(repo_id: str) -> Path:
    try:
        return Path(snapshot_download(repo_id, repo_type="model", local_files_only=is_offline()))
    except Exception as err:
        failure = hub_error(err, repo_id, repo_type="model")
        if failure is None:
            raise
        raise failure from err


def resolve_checkpoint(spec: str | Path) -> Checkpoint:
    """The checkpoint a command's `--policy`/`--checkpoint` names: a local folder (see the module doc) or a Hub id."""
    path = Path(spec)
    if path.exists():
        found = _local(path)
        if found is None:
            for folder in (path, path / PRETRAINED_DIR):
                if (folder / MODEL_FILE).is_file():  # the weights without their config: a damaged checkpoint
                    raise DamagedFileError(folder / CONFIG_FILE, "is missing", checkpoint_fix(folder))
            raise RtcnError(
                f"no policy checkpoint at {path}: expected {CONFIG_FILE} there, in {PRETRAINED_DIR}/, "
                f"or in {CHECKPOINTS_DIR}/{LAST}/{PRETRAINED_DIR}/"
            )
        return found
    if str(spec).count("/") != 1:
        raise RtcnError(f"no policy at {spec}: it is neither a local folder nor a Hub repo id USER/NAME")
    repo_id = check_repo_id(str(spec))
    found = _local(_download(repo_id))
    if found is None:
        raise RtcnError(f"Hub model {repo_id} holds no {CONFIG_FILE}: it is not a LeRobot policy")
    return Checkpoint(path=found.path, run_dir=None)


def describe(checkpoint: Checkpoint) -> str:
    """One phrase for the user: which step, and why that one."""
    step = "step unknown" if checkpoint.step is None else f"step {checkpoint.step}"
    why = {BEST: "selected by best_checkpoint.json", LAST_STEP: "the run's last checkpoint", GIVEN: "as given"}
    return f"{checkpoint.path} ({step}, {why[checkpoint.selected_by]})"


def load_checkpoint(spec: str | Path, device: str = "cpu") -> tuple[Checkpoint, TCNRunner]:
    """Resolve `spec` and load its tcn policy with its processors onto `device`."""
    checkpoint = resolve_checkpoint(spec)
    return checkpoint, load_tcn(checkpoint.path, device=device)


def checkpoint_dirs(run_dir: str | Path) -> list[tuple[int, Path]]:
    """(step, pretrained_model folder) of each numbered checkpoint of a lerobot-train output dir."""
    root = Path(run_dir) / CHECKPOINTS_DIR
    found = sorted(
        (int(d.name), d / PRETRAINED_DIR) for d in root.glob("*") if d.name.isdigit() and (d / PRETRAINED_DIR).is_dir()
    )
    if not found:
        raise RtcnError(f"no checkpoints under {root}; is {run_dir} a lerobot-train --output_dir?")
    return found


def training_episodes(dataset_cfg: dict, index: DatasetIndex) -> set[int]:
    """Episodes a lerobot-train run learned from, given its saved `dataset` config.

    Mirrors `lerobot.datasets.factory.make_train_eval_datasets`: of the selected episodes, the last
    ceil(n * eval_split) of each task (here: each robot) are held out.
    """
    base = dataset_cfg.get("episodes") or list(range(len(index.robots)))
    split = float(dataset_cfg.get("eval_split") or 0.0)
    by_robot: dict[str, list[int]] = {}
    for ep in base:
        by_robot.setdefault(index.robots[ep], []).append(ep)
    return {ep for eps in by_robot.values() for ep in eps[: len(eps) - math.ceil(len(eps) * split)]}


# What tells one dataset from another by content: the stats of what the arms did, frame by frame.
FINGERPRINT_FEATURES = (EEF_POS, STATE, ACTION)
FINGERPRINT_STATS = ("count", "mean", "std", "min", "max")


def same_dataset(trained: dict[str, dict[str, Any]], evaluated: dict[str, dict[str, Any]]) -> bool:
    """Whether a dataset whose meta/stats.json is `evaluated` is the one a checkpoint trained on, given the
    stats its normalizer saved (`TCNRunner.training_stats`): equal (float32) count, mean, std, min and max
    of the end-effector position, the state and the action. By content, not by name: a collection redone
    under the same repo id or root differs, and an untouched copy anywhere matches."""

    def values(stats: dict[str, dict[str, Any]], feature: str, stat: str) -> np.ndarray | None:
        value = stats.get(feature, {}).get(stat)
        return None if value is None else np.asarray(value, dtype=np.float32).ravel()

    for feature in FINGERPRINT_FEATURES:
        for stat in FINGERPRINT_STATS:
            a, b = values(trained, feature, stat), values(evaluated, feature, stat)
            if a is None or b is None or not np.array_equal(a, b):
                return False
    return True


def episode_fingerprints(index: DatasetIndex) -> list[bytes]:
    """Each episode's content, by episode index: the float32 bytes of the per-episode stats LeRobot keeps in
    meta/episodes (the `FINGERPRINT_STATS` of the `FINGERPRINT_FEATURES`). lerobot-edit-dataset carries them
    over unchanged when it deletes, splits or merges episodes, so an episode keeps its fingerprint. Read from
    the parquet files: LeRobotDatasetMetadata.episodes leaves the stats columns out."""
    paths = sorted((Path(index.root) / EPISODES_DIR).glob("*/*.parquet"))
    episodes = pd.concat([pd.read_parquet(path) for path in paths]).sort_values("episode_index")
    columns = [f"stats/{feature}/{stat}" for feature in FINGERPRINT_FEATURES for stat in FINGERPRINT_STATS]
    missing = [column for column in columns if column not in episodes.columns]
    if missing:
        raise RtcnError(f"{index.root}/{EPISODES_DIR} lacks the per-episode stats {', '.join(missing)}")
    return [
        b"".join(np.asarray(value, dtype=np.float32).tobytes() for value in row)
        for row in episodes[columns].itertuples(index=False)
    ]


def episodes_seen_in_training(
    train_config: dict[str, Any], training_stats: dict[str, dict[str, Any]], index: DatasetIndex
) -> set[int]:
    """Episodes of the dataset `index` that a checkpoint learned from, told by content, never by name.

    The dataset it trained on (`same_dataset` against the stats its normalizer saved): the episodes its
    saved split trained on. Another dataset, such as an edited copy (lerobot-edit-dataset delete_episodes,
    split, merge): each episode whose fingerprint (`episode_fingerprints`) is one of the trained episodes',
    when the training dataset is still at the root lerobot-train read (else none can be told apart: empty).
    """
    trained_on = train_config.get("dataset") or {}
    if not trained_on:
        return set()
    if same_dataset(training_stats, index.stats):
        return training_episodes(trained_on, index)
    root = trained_on.get("root")
    if root is None or not is_dataset(Path(root)):
        return set()
    source = read_index(Path(root), trained_on["repo_id"])
    if not same_dataset(training_stats, source.stats):
        return set()  # the training root has since been collected again or edited
    fingerprints = episode_fingerprints(source)
    trained = {fingerprints[ep] for ep in training_episodes(trained_on, source)}
    return {ep for ep, fingerprint in enumerate(episode_fingerprints(index)) if fingerprint in trained}


def training_dataset(train_config: dict) -> DatasetIndex:
    """The dataset a lerobot-train run trained on, opened (`read_index`), from its config."""
    dataset = train_config["dataset"]
    return read_index(dataset.get("root"), dataset["repo_id"])


def held_out_episodes(train_config: dict, index: DatasetIndex) -> list[int]:
    """The episodes lerobot-train held out (the last ceil(n * eval_split) of each robot's), from its config, of
    the dataset it trained on (`training_dataset`)."""
    dataset = train_config["dataset"]
    if not dataset.get("eval_split"):
        raise RtcnError("the run was trained without --dataset.eval_split, so no episode was held out")
    trained = training_episodes(dataset, index)
    return [ep for ep in dataset.get("episodes") or range(len(index.robots)) if ep not in trained]
