"""Early stopping after the fact: score every checkpoint of a run on held-out episodes, pick the best.

lerobot-train logs only the held-out total loss; what matters for imitation is the end-effector error in
cm, so each saved checkpoint is loaded and run on the episodes `--dataset.eval_split` held out.
"""

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from rtcn.episodes import Episode, load_episode
from rtcn.errors import RtcnError
from rtcn.eval.selection import read_index, training_episodes
from rtcn.metrics import error_stats_cm

from .inference import load_tcn

TRAIN_CONFIG = "train_config.json"
SCORES_FILE = "best_checkpoint.json"  # written next to checkpoints/ by write_scores


@dataclass
class CheckpointScore:
    step: int
    path: Path  # the checkpoint's pretrained_model folder
    eef_err_cm: float  # mean over every frame of the held-out episodes


def checkpoint_dirs(run_dir: str | Path) -> list[tuple[int, Path]]:
    """(step, pretrained_model folder) of each numbered checkpoint of a lerobot-train output dir."""
    root = Path(run_dir) / "checkpoints"
    found = sorted(
        (int(d.name), d / "pretrained_model")
        for d in root.glob("*")
        if d.name.isdigit() and (d / "pretrained_model").is_dir()
    )
    if not found:
        raise RtcnError(f"no checkpoints under {root}; is {run_dir} a lerobot-train --output_dir?")
    return found


def held_out_episodes(train_config: dict) -> list[int]:
    """The episodes lerobot-train held out (the last ceil(n * eval_split) of each robot's), from its config."""
    dataset = train_config["dataset"]
    if not dataset.get("eval_split"):
        raise RtcnError("the run was trained without --dataset.eval_split, so no episode was held out")
    index = read_index(Path(dataset["root"]), dataset["repo_id"])
    trained = training_episodes(dataset, index)
    return [ep for ep in dataset.get("episodes") or range(len(index.robots)) if ep not in trained]


def score_checkpoints(run_dir: str | Path, episodes: list[int] | None = None) -> list[CheckpointScore]:
    """Held-out eef error of every checkpoint; `episodes` overrides the run's own held-out split."""
    checkpoints = checkpoint_dirs(run_dir)
    train_config = json.loads((checkpoints[-1][1] / TRAIN_CONFIG).read_text())
    if episodes is None:
        episodes = held_out_episodes(train_config)
    root, repo_id = train_config["dataset"]["root"], train_config["dataset"]["repo_id"]
    data: list[Episode] = [load_episode(Path(root), ep, repo_id) for ep in episodes]
    scores = []
    for step, path in tqdm(checkpoints, desc="checkpoints", unit="ckpt"):
        runner = load_tcn(path)
        predicted = [runner.predict_eef({c: ep.images[c] for c in runner.cameras if c in ep.images}) for ep in data]
        errors = error_stats_cm(np.concatenate(predicted), np.concatenate([ep.eef_pos for ep in data]))
        scores.append(CheckpointScore(step=step, path=path, eef_err_cm=errors["mean"]))
    return scores


def select_best_checkpoint(
    run_dir: str | Path, episodes: list[int] | None = None
) -> tuple[CheckpointScore, list[CheckpointScore]]:
    """The checkpoint with the lowest held-out eef error (earliest on ties), and all the scores."""
    scores = score_checkpoints(run_dir, episodes)
    return min(scores, key=lambda s: (s.eef_err_cm, s.step)), scores


def write_scores(run_dir: str | Path, best: CheckpointScore, scores: list[CheckpointScore]) -> Path:
    """Save the selection as `<run_dir>/best_checkpoint.json` (best path first) for the eval to pick up."""
    path = Path(run_dir) / SCORES_FILE
    rows = [asdict(s) | {"path": str(s.path)} for s in scores]
    path.write_text(json.dumps({"best": asdict(best) | {"path": str(best.path)}, "scores": rows}, indent=2))
    return path
