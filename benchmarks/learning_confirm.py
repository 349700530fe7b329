"""The learning study's confirmation: a real lerobot-train run of the chosen set-up, scored on held-out episodes.

Reads what the run and the rtcn commands after it left on disk: the run's train.log (wall time at every
step, from lerobot-train's progress bar), its train_config.json, best_checkpoint.json (`rtcn best-checkpoint`:
held-out end-effector error of every checkpoint) and an `rtcn eval` metrics.json of the selected checkpoint
(cross-robot imitation). Writes a section of docs/learning.md (`confirm` unless `--section` names another
run, e.g. a longer one) and its figure, figures/learning_<section>.png.

    python benchmarks/learning_confirm.py --run-dir RUN --metrics EVAL/metrics.json [--section confirm]
"""

import argparse
import json
import re
import shlex
import sys
from pathlib import Path

from learning_study import DOC, write_section

from rtcn.eval.metrics_schema import MEAN_POSITION, UNSMOOTHED, BaselineErrors, EvalMetrics
from rtcn.runs.checkpoint import BEST_FILE, LOG_FILE, TRAIN_CONFIG_FILE, checkpoint_dirs

PROGRESS = re.compile(r"Training:\s+\d+%\|[^|]*\|\s*(\d+)/(\d+) \[(?:(\d+):)?(\d+):(\d+)<")


def wall_times(log: str) -> dict[int, float]:
    """Seconds since the start of training at each step lerobot-train's progress bar printed."""
    times: dict[int, float] = {}
    for step, _, hours, minutes, seconds in PROGRESS.findall(log):
        times[int(step)] = int(hours or 0) * 3600 + int(minutes) * 60 + int(seconds)
    return times


def nearest(times: dict[int, float], step: int) -> float:
    return times[min(times, key=lambda s: abs(s - step))]


def plot(rows: list[tuple[int, float, float, float]], baseline: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot([r[1] / 60 for r in rows], [r[3] for r in rows], marker="o", label="held-out median")
    ax.plot([r[1] / 60 for r in rows], [r[2] for r in rows], marker=".", label="held-out mean")
    ax.axhline(baseline, color="k", linestyle="--", linewidth=1, label="mean position (median)")
    ax.set_yscale("log")
    ax.set_xlabel("lerobot-train wall time (min), 2 CPU cores")
    ax.set_ylabel("end-effector error (cm)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run-dir", type=Path, required=True, help="the lerobot-train --output_dir")
    parser.add_argument(
        "--metrics", type=Path, required=True, help="`rtcn eval` metrics.json of the selected checkpoint"
    )
    parser.add_argument("--doc", type=Path, default=DOC)
    parser.add_argument("--section", default="confirm", help="the section (between its markers) and figure name")
    args = parser.parse_args()
    log = (args.run_dir / LOG_FILE).read_text()
    times = wall_times(log)
    scores = json.loads((args.run_dir / BEST_FILE).read_text())
    train_config = json.loads((checkpoint_dirs(args.run_dir)[-1][1] / TRAIN_CONFIG_FILE).read_text())
    metrics = EvalMetrics.load(args.metrics)
    overall = metrics.aggregate.overall
    rows = [(s["step"], nearest(times, s["step"]), s["eef_err_cm"], s["eef_median_cm"]) for s in scores["scores"]]
    best = scores["best"]
    baseline = overall.baselines[MEAN_POSITION].prediction_cm.median
    figure = args.doc.parent / "figures" / f"learning_{args.section}.png"
    plot(rows, baseline, figure)

    command = log.splitlines()[0].removeprefix("$ ") if log.startswith("$ ") else None
    data = train_config["dataset"]
    policy = train_config["policy"]
    lines = [
        f"Command: `{shlex.join(['python', 'benchmarks/learning_confirm.py', *sys.argv[1:]])}`",
        "",
        (f"Training command: `{command}`." if command else "")
        + f" lerobot-train ran {train_config['steps']} steps of batch {train_config['batch_size']} on "
        f"{len(data.get('episodes') or []) or 'all'} episodes of `{data['repo_id']}` (eval_split "
        f"{data.get('eval_split')}), policy tcn_weight {policy['tcn_weight']}, conv_channels "
        f"{policy['conv_channels']}, fusion {policy['fusion']}, image_size {policy['image_size']}, in "
        f"{max(times.values()) / 60:.1f} min of training wall time on 2 CPU cores.",
        "",
        f"![{args.section} run](figures/{figure.name})",
        "",
        "| step | wall time (min) | held-out mean (cm) | held-out median (cm) |",
        "|---|---|---|---|",
        *[f"| {step} | {wall / 60:.1f} | {mean:.2f} | {median:.2f} |" for step, wall, mean, median in rows],
        "",
        f"Selected checkpoint (lowest held-out mean): step {best['step']}, median {best['eef_median_cm']:.2f} cm, "
        f"mean {best['eef_err_cm']:.2f} cm. Cross-robot eval of it (`rtcn eval` on `{metrics.dataset.repo_id}`, "
        f"{len(metrics.evaluated_episodes)} held-out source episodes x {len(metrics.aggregate.matrix.targets)}"
        " target arms, errors pooled over every frame, cm):",
        "",
        "| error | median | mean | p95 |",
        "|---|---|---|---|",
    ]
    unsmoothed = overall.baselines.get(UNSMOOTHED, BaselineErrors())
    mean_position = overall.baselines[MEAN_POSITION]
    for name, stats in (
        ("prediction, smoothed (handed to robot B)", overall.prediction_cm),
        ("prediction, raw per frame", unsmoothed.prediction_cm),
        ("prediction, mean position", mean_position.prediction_cm),
        ("imitation (robot B following the smoothed prediction)", overall.imitation_cm),
        ("imitation, raw per-frame path", unsmoothed.imitation_cm),
        ("imitation, mean position", mean_position.imitation_cm),
        ("floor (robot B replaying the true path)", overall.floor_cm),
    ):
        if stats:
            lines.append(f"| {name} | {stats.median:.2f} | {stats.mean:.2f} | {stats.p95:.2f} |")
    lines += ["", f"Imitation / floor (means): {overall.imitation_over_floor:.2f}."]
    write_section(args.doc, args.section, "\n".join(lines))


if __name__ == "__main__":
    main()
