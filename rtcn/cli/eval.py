"""`rtcn eval`: watch robot A, act with robot B, measure, report (flags from CrossRobotEvalConfig)."""

import argparse

from rtcn.cli.flags import (
    LEAD_HELP,
    OUT_HELP,
    REPO_ID_HELP,
    ROOT_HELP,
    add_command,
    add_config_flags,
    config_from_args,
)
from rtcn.configs.eval import RENDER_ALL, RENDER_CHOICES, CrossRobotEvalConfig
from rtcn.robots import ROBOTS
from rtcn.workers import AUTO_WORKERS

WORKERS_HELP = (
    "processes the source episodes are spread over (at most one per episode), each with its own policy copy and "
    f"simulators; unset: one per CPU core, at most {AUTO_WORKERS}; the numbers are the same for any count"
)
CHECKPOINT_HELP = "a run folder, checkpoints/<step>, its pretrained_model/, or a Hub model repo id USER/NAME"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "eval",
        help="cross-robot imitation eval of a tcn checkpoint: metrics.json, figures, report",
        description=(
            "For every source episode and target robot: predict the source's end-effector path from its "
            "video, replay it on the target in robosuite, and measure prediction, imitation and floor "
            "errors (cm), baselines, and embedding alignment (of the pairs rendered, --render). Writes "
            "OUT/metrics.json and OUT/report.md."
        ),
    )
    add_config_flags(
        parser,
        CrossRobotEvalConfig,
        {
            "policy": f"tcn checkpoint: {CHECKPOINT_HELP}",
            "root": ROOT_HELP,
            "repo_id": REPO_ID_HELP,
            "out": f"{OUT_HELP} for metrics.json and the report",
            "episodes": "source episode indices; unset: those the policy did not train on (all, if it trained on every one)",
            "sources": f"source robots to watch, of {', '.join(ROBOTS)}; unset: all",
            "targets": f"target robots that imitate, of {', '.join(ROBOTS)}",
            "baseline_policy": f"supervised-only tcn checkpoint (tcn_weight=0) to compare against: {CHECKPOINT_HELP}",
            "holdout_robot": "leave-one-robot-out: evaluate only this robot as the source and report it as its own table",
            "smoothing_hz": "low-pass cutoff (Hz) of the predicted path before robot B replays it; 0: the raw "
            "per-frame path (the raw path is always reported too, as the `unsmoothed` baseline)",
            "lead": LEAD_HELP,
            "noise_ratio": "the causal filter of the `causal` row (what lerobot-eval's rtcn_imitation env commands): "
            "its process over measurement noise; smaller smooths more (default fitted on training episodes)",
            "device": "torch device for the policy",
            "workers": WORKERS_HELP,
            "resume": "continue the eval that failed, was interrupted or killed in --out: measure only the pairs "
            "its OUT/partial/ lacks (same arguments; --workers may differ)",
            "skip_bad_episodes": "leave out a source episode whose video does not decode (listed in metrics.json "
            "and the report) instead of stopping",
            "render": f"pairs whose imitation robot B renders (video, source-vs-imitation alignment), of "
            f"{', '.join(RENDER_CHOICES)}: report, each source robot's first episode onto every target; all, "
            "every pair; the others replay unrendered, with the same cm numbers",
        },
        policy={"metavar": "CKPT"},
        baseline_policy={"metavar": "CKPT"},
        root={"metavar": "DIR"},
        out={"metavar": "DIR"},
        episodes={"metavar": "N"},
        sources={"metavar": "ROBOT"},
        targets={"metavar": "ROBOT"},
        holdout_robot={"metavar": "ROBOT"},
        lead={"metavar": "FRAMES"},
        noise_ratio={"metavar": "RATIO"},
        workers={"metavar": "N"},
        render={"metavar": "WHICH"},
    )
    parser.set_defaults(func=handle_eval)


def handle_eval(args: argparse.Namespace) -> None:
    cfg = config_from_args(CrossRobotEvalConfig, args)
    cfg.validate()  # a bad choice is one line before torch and LeRobot load
    from rtcn.eval.cross_robot import METRICS_FILE, run_eval
    from rtcn.eval.metrics_schema import CAUSAL

    metrics = run_eval(cfg)
    policy, overall = metrics.policy, metrics.aggregate.overall
    step = "unknown step" if policy.step is None else f"step {policy.step}"
    print(f"evaluated {policy.path} at {step} ({policy.selected_by})")
    means = {"prediction": overall.prediction_cm, "imitation": overall.imitation_cm, "floor": overall.floor_cm}
    means["floor at lead 0"] = overall.floor_uncompensated_cm
    means["live imitation (causal, as lerobot-eval)"] = overall.baselines[CAUSAL].imitation_cm
    print(", ".join(f"{k} {v.mean:.2f} cm" for k, v in means.items()) + " (means over frames)")
    rendered = "every pair" if cfg.render == RENDER_ALL else "the report's pairs; --render all for every pair"
    print(f"rendered robot B for {len(metrics.rendered_pairs)} of {len(metrics.pairs)} pairs ({rendered})")
    if metrics.skipped_episodes:
        print(f"skipped {len(metrics.skipped_episodes)} episode(s) whose video does not decode (see metrics.json)")
    print(f"wrote {args.out / METRICS_FILE} and {args.out / metrics.outputs['report_md']}")
