"""`rtcn eval`: watch robot A, act with robot B, measure, report (a thin layer over `run_eval`)."""

import argparse
from pathlib import Path

from rtcn.cli import add_command
from rtcn.robots import ROBOTS


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "eval",
        help="cross-robot imitation eval of a tcn checkpoint: metrics.json, figures, report",
        description=(
            "For every source episode and target robot: predict the source's end-effector path from its "
            "video, replay it on the target in robosuite, and measure prediction, imitation and floor "
            "errors (cm), baselines, and embedding alignment. Writes OUT/metrics.json and OUT/report.md."
        ),
    )
    parser.add_argument(
        "--policy", type=Path, required=True, metavar="CKPT", help="tcn checkpoint (pretrained_model dir or run dir)"
    )
    parser.add_argument("--root", type=Path, required=True, metavar="DIR", help="dataset written by `rtcn collect`")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for metrics.json and the report")
    parser.add_argument(
        "--repo-id", default=None, help="dataset repo id; unset: the one the collection was written with"
    )
    parser.add_argument(
        "--episodes",
        type=int,
        nargs="+",
        default=None,
        metavar="N",
        help="source episode indices; unset: those the policy did not train on (all, if it trained on every one)",
    )
    parser.add_argument(
        "--sources",
        nargs="+",
        default=None,
        metavar="ROBOT",
        help=f"source robots to watch, of {', '.join(ROBOTS)}; unset: all",
    )
    parser.add_argument(
        "--targets", nargs="+", default=list(ROBOTS), metavar="ROBOT", help="target robots that imitate"
    )
    parser.add_argument(
        "--baseline-policy",
        type=Path,
        default=None,
        metavar="CKPT",
        help="supervised-only tcn checkpoint (tcn_weight=0) to compare against",
    )
    parser.add_argument(
        "--holdout-robot",
        default=None,
        metavar="ROBOT",
        help="leave-one-robot-out: evaluate only this robot as the source and report it as its own table",
    )
    parser.add_argument("--device", default="cpu", help="torch device for the policy")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> None:
    from rtcn.eval.cross_robot import METRICS_FILE, CrossRobotEvalConfig, run_eval

    cfg = CrossRobotEvalConfig(
        policy=args.policy,
        root=args.root,
        out=args.out,
        repo_id=args.repo_id,
        episodes=args.episodes,
        sources=args.sources,
        targets=args.targets,
        baseline_policy=args.baseline_policy,
        holdout_robot=args.holdout_robot,
        device=args.device,
    )
    metrics = run_eval(cfg)
    overall = metrics["aggregate"]["overall"]
    means = {k: overall[f"{k}_cm"]["mean"] for k in ("prediction", "imitation", "floor")}
    print(", ".join(f"{k} {v:.2f} cm" for k, v in means.items()) + " (means over frames)")
    print(f"wrote {args.out / METRICS_FILE} and {args.out / metrics['outputs']['report_md']}")
