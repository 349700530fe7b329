"""Samples/s of lerobot-train with the tcn policy against the same model's bare forward+backward.

    python benchmarks/train_speed.py [--root DATASET] [--steps 40] [--batch-size 8] [--workers 0 1 2]

The bare model trains on preprocessed batches already in memory (no decoding, sampling or normalisation);
the loop's samples/s come from lerobot-train's own log (batch / (update_s + data_s)), leaving out the first
log window (start-up). Both run here, on the same dataset and config; the table goes to docs/RESULTS.md.
Without --root a small dataset (4 arms x 2 episodes x 60 frames, 64 px) is collected first.
"""

import argparse
import re
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets import LeRobotDataset, LeRobotDatasetMetadata
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.policies.factory import make_policy, make_pre_post_processors
from results import markdown_table, write_section

from rtcn.collect import CollectConfig, collect_dataset
from rtcn.data.episodes import locate_dataset
from rtcn.policies.tcn import TCNConfig
from rtcn.runs.train import run_training

_WINDOW = re.compile(r"updt_s:([0-9.]+) data_s:([0-9.]+)")


def bare_samples_per_s(root: Path, repo_id: str, steps: int, batch_size: int) -> float:
    """The model alone: forward + backward + AdamW step on a few cached, preprocessed batches."""
    config = TCNConfig(device="cpu")
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    dataset = LeRobotDataset(repo_id, root=root, delta_timestamps=resolve_delta_timestamps(config, meta))
    policy = make_policy(config, ds_meta=meta)
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=meta.stats)
    loader = torch.utils.data.DataLoader(dataset, batch_size=batch_size, shuffle=True, drop_last=True)
    batches = [preprocessor(batch) for batch, _ in zip(loader, range(4), strict=False)]
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=config.optimizer_lr)
    policy.train()

    def step(batch: dict) -> None:
        loss, _ = policy.forward(batch)
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()

    step(batches[0])  # warm-up, like the loop's discarded first window
    start = time.perf_counter()
    for i in range(steps):
        step(batches[i % len(batches)])
    return steps * batch_size / (time.perf_counter() - start)


def loop_timings(log: str) -> tuple[float, float]:
    """Mean (update_s, data_s) per step over the log windows after the first (start-up)."""
    windows = np.array([[float(u), float(d)] for u, d in _WINDOW.findall(log)][1:])
    if len(windows) == 0:
        raise RuntimeError("lerobot-train logged fewer than two windows; raise --steps")
    update, data = windows.mean(axis=0)
    return float(update), float(data)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", type=Path, default=None, help="dataset to train on (default: collect one)")
    parser.add_argument("--steps", type=int, default=40, help="training steps per configuration")
    parser.add_argument("--batch-size", type=int, default=8, help="samples per step")
    parser.add_argument("--workers", type=int, nargs="+", default=[0, 1, 2], help="DataLoader workers to try")
    parser.add_argument("--backends", nargs="+", default=["pyav", "torchcodec"], help="video backends to try")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="rtcn_train_speed_") as tmp:
        body = measure(args, Path(tmp))
    print(body)
    print(f"wrote {write_section('Training speed: lerobot-train loop vs bare model', body)}")


def measure(args: argparse.Namespace, work: Path) -> str:
    """Run the bare model and every (backend, workers) loop; return the Markdown section body."""
    root = args.root
    if root is None:
        root = work / "dataset"
        collect_dataset(
            CollectConfig(root=root, repo_id="local/train_speed", episodes=2, frames=60, image_size=64, seed=0)
        )
    repo_id, root = locate_dataset(root)

    bare = bare_samples_per_s(root, repo_id, args.steps, args.batch_size)
    rows: list[list[object]] = [["bare model, own loop (tensors in memory)", "-", "-", bare, "-", "-", "-"]]
    for backend in args.backends:
        for workers in args.workers:
            out = work / f"run_{backend}_{workers}"
            overrides = [f"--dataset.video_backend={backend}", f"--num_workers={workers}", "--log_freq=10"]
            run_training(root, repo_id, out, args.steps, args.batch_size, overrides=overrides, quiet=True)
            log = (out / "train.log").read_text()
            used = "pyav (fallback)" if backend != "pyav" and "Falling back to 'pyav'" in log else backend
            update, data = loop_timings(log)
            sps = args.batch_size / (update + data)
            rows.append(["lerobot-train", used, workers, sps, update, data, f"{data / update:+.0%}"])

    config = TCNConfig(device="cpu")
    frames = len(config.observation_delta_indices)
    header = ["path", "video backend", "workers", "samples/s", "model s/step", "data wait s/step", "loop cost"]
    table = markdown_table(header, rows)
    return (
        f"Default tcn config (conv_softargmax, triplet: {frames} frames x 2 cameras per sample), batch "
        f"{args.batch_size}, {args.steps} steps per row, on {torch.get_num_threads()} torch threads. "
        "Goal: the loop costs at most +30% on top of the bare model. 'model s/step' is lerobot-train's own "
        "`updt_s` (forward + backward + optimizer on a batch already in memory: the bare model, timed on the same "
        "steps), 'data wait' its `data_s` (decoding, sampling, normalisation not hidden by workers); loop cost = "
        "data wait / model time. The first row trains the same model in a plain loop in this process, as a cross-"
        "check; on a shared 2-core machine its two intra-op threads contend with other jobs, so it can come out "
        "slower than the update step inside lerobot-train.\n\n" + table
    )


if __name__ == "__main__":
    main()
