"""`rtcn train` (lerobot-train with the tcn policy) and `rtcn best-checkpoint` (held-out early stopping)."""

import argparse
from pathlib import Path

from rtcn.cli import add_command
from rtcn.episodes import locate_dataset

from .selection import select_best_checkpoint, write_scores
from .train import LOSSES, run_training


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "train",
        help="train the tcn policy with the stock lerobot-train loop",
        description="Run lerobot-train with --policy.type=tcn on a collected dataset (CPU, offline). Extra "
        "lerobot-train flags go after `--`, e.g. `-- --dataset.eval_split=0.2 --eval_steps=100`.",
    )
    p.add_argument("--root", type=Path, help="dataset folder (from rtcn collect); or give --repo-id alone")
    p.add_argument("--repo-id", default=None, help="dataset repo id (default: the one the collection recorded)")
    p.add_argument("--output-dir", type=Path, required=True, help="new folder for checkpoints and train.log")
    p.add_argument("--steps", type=int, default=2000, help="optimizer steps")
    p.add_argument("--batch-size", type=int, default=8, help="samples (anchor frames) per step")
    p.add_argument("--loss", default="triplet", choices=LOSSES, help="time-contrastive loss, or regression only")
    p.add_argument("overrides", nargs="*", help="extra lerobot-train --key=value flags (after --)")
    p.set_defaults(func=run_train)

    p = add_command(
        subparsers,
        "best-checkpoint",
        help="pick the checkpoint of a run with the lowest held-out end-effector error",
        description="Load every checkpoint of a lerobot-train run, predict the episodes its "
        "--dataset.eval_split held out and report the mean end-effector error (cm) of each.",
    )
    p.add_argument("--run-dir", type=Path, required=True, help="the lerobot-train --output_dir")
    p.add_argument(
        "--episodes", type=int, nargs="+", default=None, help="score on these episodes instead of the held-out ones"
    )
    p.set_defaults(func=run_best_checkpoint)


def run_train(args: argparse.Namespace) -> None:
    repo_id, root = locate_dataset(args.root, args.repo_id)
    out = run_training(root, repo_id, args.output_dir, args.steps, args.batch_size, args.loss, args.overrides)
    print(f"checkpoints in {out / 'checkpoints'}; log in {out / 'train.log'}")


def run_best_checkpoint(args: argparse.Namespace) -> None:
    best, scores = select_best_checkpoint(args.run_dir, args.episodes)
    for score in scores:
        print(f"step {score.step:>7}: held-out eef error {score.eef_err_cm:6.2f} cm")
    print(
        f"best: {best.path} ({best.eef_err_cm:.2f} cm at step {best.step}); saved to {write_scores(args.run_dir, best, scores)}"
    )
