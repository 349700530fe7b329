"""`rtcn train` (lerobot-train with the tcn policy) and `rtcn best-checkpoint` (held-out early stopping)."""

import argparse
from collections import Counter
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

from rtcn.cli.flags import add_command, add_dataset_flags, check_overrides
from rtcn.configs.train import LOSSES
from rtcn.errors import RtcnError, check_positive
from rtcn.robots import check_robots

if TYPE_CHECKING:
    from rtcn.data.index import DatasetIndex
    from rtcn.runs.train import TrainJob


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "train",
        help="train the tcn policy with the stock lerobot-train loop",
        description="Run lerobot-train with --policy.type=tcn on a collected dataset (CPU, offline). Extra "
        "lerobot-train flags go after `--`, e.g. `-- --dataset.eval_split=0.2 --eval_steps=100`.",
    )
    add_dataset_flags(p)
    p.add_argument(
        "--out", "--output-dir", dest="out", type=Path, required=True, help="new folder for checkpoints and train.log"
    )
    # The defaults are the recipes' (recipes/train_*.sh call this command) and the learning study's set-up.
    p.add_argument("--steps", type=int, default=3000, help="optimizer steps")
    p.add_argument("--batch-size", type=int, default=32, help="samples (moments) per step")
    p.add_argument(
        "--loss",
        default=None,
        choices=LOSSES,
        help="time-contrastive loss, or regression only (unset: the policy's default)",
    )
    p.add_argument(
        "--eval-split",
        type=float,
        default=0.1,
        help="held-out share of each arm's episodes (lerobot's dataset.eval_split)",
    )
    p.add_argument(
        "--eval-every",
        type=int,
        default=375,
        help="steps between held-out evaluations and checkpoints (for early stopping)",
    )
    p.add_argument("--num-workers", type=int, default=2, help="lerobot-train data loader processes")
    p.add_argument("overrides", nargs="*", help="extra lerobot-train --key=value flags (after --)")
    p.set_defaults(func=handle_train)

    p = add_command(
        subparsers,
        "best-checkpoint",
        help="pick the checkpoint of a run with the lowest held-out end-effector error",
        description="Load every checkpoint of a lerobot-train run, predict the episodes its "
        "--dataset.eval_split held out and report the mean end-effector error (cm) of each; "
        "writes RUN_DIR/best_checkpoint.json.",
    )
    p.add_argument("--run-dir", type=Path, required=True, help="the `rtcn train --out` (lerobot-train --output_dir)")
    p.add_argument(
        "--episodes", type=int, nargs="+", default=None, help="score on these episodes instead of the held-out ones"
    )
    p.set_defaults(func=handle_best_checkpoint)

    p = add_command(
        subparsers,
        "episodes",
        help="print episode indices of a dataset (by robot, or those a training split holds out), comma-separated",
        description="Episode lists for `rtcn train -- --dataset.episodes=[...]` and `rtcn eval --episodes`, read "
        "from the dataset's metadata with the split rule lerobot-train applies.",
    )
    add_dataset_flags(p)
    p.add_argument("--robots", nargs="+", default=None, metavar="ROBOT", help="only these robots' episodes")
    p.add_argument("--exclude-robot", default=None, metavar="ROBOT", help="leave this robot's episodes out")
    p.add_argument(
        "--held-out",
        type=float,
        default=None,
        metavar="SPLIT",
        help="only the episodes `--dataset.eval_split=SPLIT` holds out (the last ceil(n * SPLIT) of each robot)",
    )
    p.set_defaults(func=handle_episodes)


# Policy flags lerobot-train reads before (or besides) the tcn config: the class, a saved policy, plugins.
LEROBOT_POLICY_FLAGS = ("type", "path", "discover_packages_path", "device", "push_to_hub", "repo_id")


def check_train_args(args: argparse.Namespace) -> "DatasetIndex":
    """Every check that can run before lerobot-train starts (a bad value there is a traceback minutes in,
    or never an error at all); returns the dataset's index."""
    for flag, value in (("--steps", args.steps), ("--batch-size", args.batch_size), ("--eval-every", args.eval_every)):
        check_positive(flag, value)
    if args.num_workers < 0:
        raise RtcnError(f"--num-workers must be >= 0 (0: load in the training process), got {args.num_workers}")
    if not 0 <= args.eval_split < 1:
        raise RtcnError(
            f"--eval-split must be in [0, 1) (the held-out share of each arm's episodes), got {args.eval_split}"
        )
    from rtcn.data.index import read_index
    from rtcn.policies.tcn.configuration_tcn import TCNConfig
    from rtcn.runs.checkpoint import training_episodes

    check_overrides(TCNConfig, "policy", args.overrides, passed_on=LEROBOT_POLICY_FLAGS, fixed={"device": "cpu"})
    index = read_index(args.root, args.repo_id)
    if args.eval_split and not any(o.startswith("--dataset.episodes") for o in args.overrides):
        if not training_episodes({"episodes": None, "eval_split": args.eval_split}, index):
            per_robot = max(Counter(index.robots).values())
            raise RtcnError(
                f"--eval-split {args.eval_split} holds out every episode (the last ceil(n x {args.eval_split}) "
                f"of each arm's; the dataset has at most {per_robot} per arm): collect more episodes per arm, "
                "or pass --eval-split 0"
            )
    return index


def train_job(args: argparse.Namespace) -> "TrainJob":
    """The lerobot-train run `rtcn train` makes of its flags (checked first), without starting it."""
    index = check_train_args(args)
    from rtcn.runs.train import TrainJob

    split = [f"--dataset.eval_split={args.eval_split}", f"--eval_steps={args.eval_every}"] if args.eval_split else []
    flags = [*split, f"--save_freq={args.eval_every}", f"--log_freq={max(1, args.eval_every // 5)}"]
    flags.append(f"--num_workers={args.num_workers}")
    overrides = [*flags, *args.overrides]
    return TrainJob(index.root, index.repo_id, args.out, args.steps, args.batch_size, args.loss, overrides)


def handle_train(args: argparse.Namespace) -> None:
    job = train_job(args)
    from rtcn.runs.checkpoint import CHECKPOINTS_DIR, LOG_FILE
    from rtcn.runs.train import run_training

    out = run_training(**asdict(job))
    print(f"checkpoints in {out / CHECKPOINTS_DIR}; log in {out / LOG_FILE}")


def handle_best_checkpoint(args: argparse.Namespace) -> None:
    from rtcn.runs.best_checkpoint import select_best_checkpoint, write_scores

    best, scores = select_best_checkpoint(args.run_dir, args.episodes)
    for score in scores:
        print(
            f"step {score.step:>7}: held-out eef error mean {score.eef_err_cm:6.2f} cm, median {score.eef_median_cm:6.2f} cm"
        )
    print(
        f"best: {best.path} ({best.eef_err_cm:.2f} cm at step {best.step}); saved to {write_scores(args.run_dir, best, scores)}"
    )


def handle_episodes(args: argparse.Namespace) -> None:
    if args.held_out is not None and not 0 < args.held_out < 1:
        raise RtcnError(f"--held-out must be in (0, 1) (an eval_split), got {args.held_out}")
    from rtcn.data.index import read_index
    from rtcn.runs.checkpoint import training_episodes

    index = read_index(args.root, args.repo_id)
    episodes = list(range(len(index.robots)))
    if args.held_out is not None:
        trained = training_episodes({"episodes": None, "eval_split": args.held_out}, index)
        episodes = [ep for ep in episodes if ep not in trained]
    if args.robots is not None:
        episodes = [ep for ep in episodes if index.robots[ep] in check_robots(args.robots)]
    if args.exclude_robot is not None:
        episodes = [ep for ep in episodes if index.robots[ep] != check_robots([args.exclude_robot])[0]]
    print(",".join(map(str, episodes)))
