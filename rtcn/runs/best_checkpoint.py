"""Early stopping after the fact: score every checkpoint of a run on held-out episodes, pick the best.

lerobot-train logs only the held-out total loss; what matters for imitation is the end-effector error in
cm, so each saved checkpoint is loaded and run on the episodes `--dataset.eval_split` held out.
"""

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from rtcn.data.episodes import Episode, EpisodeReader
from rtcn.metrics import error_stats_cm
from rtcn.policies.tcn.inference import EpisodeReading, load_tcn, pixel_errors
from rtcn.runs.checkpoint import BEST_FILE, checkpoint_dirs, held_out_episodes, resolve_checkpoint, training_dataset

SCORES_FILE = BEST_FILE  # written next to checkpoints/ by write_scores; read by resolve_checkpoint


@dataclass
class CheckpointScore:
    step: int
    path: Path  # the checkpoint's pretrained_model folder
    eef_err_cm: float  # mean over every frame of the held-out episodes (the selection criterion)
    eef_median_cm: float  # median over the same frames
    # Keypoint reader only: camera -> median distance (pixels of the recorded image) between the pixel it reads
    # and the recorded eef pixel, over the held-out frames where that pixel is in view
    pixel_median_px: dict[str, float] | None = None


def score_checkpoints(run_dir: str | Path, episodes: list[int] | None = None) -> list[CheckpointScore]:
    """Held-out eef error of every checkpoint; `episodes` overrides the run's own held-out split."""
    checkpoints = checkpoint_dirs(run_dir)
    train_config = resolve_checkpoint(checkpoints[-1][1]).train_config
    index = training_dataset(train_config)
    if episodes is None:
        episodes = held_out_episodes(train_config, index)
    reader = EpisodeReader(index)
    data: list[Episode] = [reader.read(ep) for ep in episodes]
    scores = []
    for step, path in tqdm(checkpoints, desc="checkpoints", unit="ckpt"):
        runner = load_tcn(path)
        cameras = runner.read_cameras(index.cameras)
        images = [{c: ep.images[c] for c in cameras} for ep in data]
        readings = [
            runner.read_episode(im, camera_labels=ep.camera_labels) for im, ep in zip(images, data, strict=True)
        ]
        eef = np.concatenate([reading.eef for reading in readings])
        errors = error_stats_cm(eef, np.concatenate([ep.eef_pos for ep in data]))
        pixels = median_pixel_errors(readings, data) if runner.reads_keypoints else None
        scores.append(CheckpointScore(step, path, errors["mean"], errors["median"], pixels))
    return scores


def median_pixel_errors(readings: list[EpisodeReading], episodes: list[Episode]) -> dict[str, float]:
    """Camera -> median pixel error of a keypoint reader over the frames where the recorded pixel is in view."""
    errors: dict[str, list[np.ndarray]] = {}
    for reading, ep in zip(readings, episodes, strict=True):
        for cam, distances in pixel_errors(reading.pixels, ep.camera_labels).items():
            errors.setdefault(cam, []).append(distances)
    return {cam: float(np.median(np.concatenate(parts))) for cam, parts in errors.items()}


def select_best_checkpoint(
    run_dir: str | Path, episodes: list[int] | None = None
) -> tuple[CheckpointScore, list[CheckpointScore]]:
    """The checkpoint with the lowest held-out eef error (earliest on ties), and all the scores."""
    scores = score_checkpoints(run_dir, episodes)
    return min(scores, key=lambda s: (s.eef_err_cm, s.step)), scores


def write_scores(run_dir: str | Path, best: CheckpointScore, scores: list[CheckpointScore]) -> Path:
    """Save the selection as `<run_dir>/best_checkpoint.json` (best first); from then on `resolve_checkpoint`
    (so `rtcn eval --policy RUN_DIR`, `rtcn push-policy`) takes that checkpoint for the run folder."""
    path = Path(run_dir) / SCORES_FILE
    rows = [asdict(s) | {"path": str(s.path)} for s in scores]
    path.write_text(json.dumps({"best": asdict(best) | {"path": str(best.path)}, "scores": rows}, indent=2))
    return path
