"""The unseen-arm table: each leave-one-arm-out fold of recipes/unseen_arm.sh, unseen arm against seen arms.

    python benchmarks/unseen_arm.py --out outputs/unseen_arm --folds UR5e Kinova3 Jaco Panda [--title T]

Reads OUT/eval/no_<ARM>/unseen/metrics.json (the left-out arm watched, every target imitating) and
OUT/eval/no_<ARM>/seen/metrics.json (the same policy watching its training arms' held-out episodes), writes the
table and a figure (docs/figures/, named after the title, so each variant of the recipe keeps its own) into
docs/RESULTS.md and checks them against the goals of issues 16 and 27.
"""

import argparse
import re
from pathlib import Path

from results import RESULTS_PATH, markdown_table, write_section

from rtcn.errors import RtcnError
from rtcn.eval.metrics_schema import MEAN_POSITION, UNSMOOTHED, ErrorStats, EvalMetrics, OverallErrors
from rtcn.robots import DEFAULT_ROBOTS

FIGURES = RESULTS_PATH.parent / "figures"
SIX_ARMS = list(DEFAULT_ROBOTS)  # the recipe's default training arms
GOAL_MEDIAN_CM, GOAL_RATIO, GOAL_IMITATION_OVER_FLOOR = 2.0, 1.5, 2.0


def median_mean(stats: ErrorStats) -> str:
    return f"{stats.median:.2f} / {stats.mean:.2f}"


def fold_row(arm: str, unseen: EvalMetrics, seen: EvalMetrics) -> dict:
    """The numbers of one fold: prediction smoothed and raw (median, mean), imitation / floor, unseen / seen."""
    u, s = unseen.aggregate.overall, seen.aggregate.overall
    return {
        "arm": arm,
        "unseen": u,
        "seen": s,
        "ratio": u.prediction_cm.median / s.prediction_cm.median,
        "unseen_interval": mean_interval(unseen),
        "seen_interval": mean_interval(seen),
        "step": unseen.policy.step,
        "episodes": (len(unseen.evaluated_episodes), len(seen.evaluated_episodes)),
    }


def mean_interval(metrics: EvalMetrics, draws: int = 2000, seed: int = 0) -> str:
    """95% bootstrap interval of the smoothed prediction mean over the eval's episodes (cm): episodes resampled
    with replacement, each draw's mean weighted by frames, as the pooled mean weights them (metrics.json keeps
    each episode's mean, not its frames, so the interval is the mean's, not the median's)."""
    import numpy as np

    means = np.array([ep.prediction_cm.mean for ep in metrics.episodes])
    frames = np.array([ep.frames for ep in metrics.episodes], dtype=float)
    picks = np.random.default_rng(seed).integers(len(means), size=(draws, len(means)))
    resampled = (means[picks] * frames[picks]).sum(1) / frames[picks].sum(1)
    low, high = np.percentile(resampled, [2.5, 97.5])
    return f"{low:.2f}-{high:.2f}"


def raw_prediction(table: OverallErrors) -> ErrorStats:
    return table.baselines[UNSMOOTHED].prediction_cm


def lead_sentence(metrics: EvalMetrics) -> str:
    """Which lead robot B's replays ran at: metrics.json records it from schema 2 on (older ones replayed at 0)."""
    leads = getattr(metrics, "lead_frames", None)
    if not leads:
        return "Robot B's replays (imitation, baselines, floor) are uncompensated: lead 0, written before rtcn compensated the controller lag."
    return (
        "Robot B's replays are commanded ahead by each target's lead (frames): "
        + ", ".join(f"{robot} {lead:g}" for robot, lead in leads.items())
        + "."
    )


def table(rows: list[dict]) -> str:
    header = [
        "left-out arm",
        "unseen: prediction smoothed, median / mean (cm)",
        "unseen: raw, median / mean (cm)",
        "unseen: mean-position baseline, median (cm)",
        "unseen as source: imitation / floor (cm, means)",
        "imitation / floor",
        "seen arms: prediction smoothed, median / mean (cm)",
        "seen arms: raw, median / mean (cm)",
        "unseen / seen (smoothed medians)",
        "episodes (unseen, seen)",
        "checkpoint step",
    ]
    body = []
    for r in rows:
        u, s = r["unseen"], r["seen"]
        body.append(
            [
                r["arm"],
                median_mean(u.prediction_cm),
                median_mean(raw_prediction(u)),
                f"{u.baselines[MEAN_POSITION].prediction_cm.median:.2f}",
                f"{u.imitation_cm.mean:.2f} / {u.floor_cm.mean:.2f}",
                f"{u.imitation_over_floor:.2f}",
                median_mean(s.prediction_cm),
                median_mean(raw_prediction(s)),
                f"{r['ratio']:.2f}",
                f"{r['episodes'][0]}, {r['episodes'][1]}",
                str(r["step"]),
            ]
        )
    return markdown_table(header, body)


def base_errors(fold: Path) -> OverallErrors | None:
    """The fold's policy on its training arms as robosuite builds them (the recipe's `base` eval, written only when
    the folds trained on procedural arms): what the procedural look costs on the arms it was drawn from."""
    path = fold / "base" / "metrics.json"
    return EvalMetrics.load(path).aggregate.overall if path.exists() else None


def base_table(rows: list[dict], base: dict[str, OverallErrors]) -> str:
    header = [
        "left-out arm",
        "training arms as robosuite builds them: prediction smoothed, median / mean (cm)",
        "raw, median / mean (cm)",
        "mean-position baseline, median (cm)",
        "procedural seen arms: prediction smoothed, median / mean (cm)",
    ]
    body = [
        [
            r["arm"],
            median_mean(base[r["arm"]].prediction_cm),
            median_mean(raw_prediction(base[r["arm"]])),
            f"{base[r['arm']].baselines[MEAN_POSITION].prediction_cm.median:.2f}",
            median_mean(r["seen"].prediction_cm),
        ]
        for r in rows
        if r["arm"] in base
    ]
    return (
        "The same checkpoints watching the held-out episodes of the arms the procedural ones were drawn from, "
        "unscaled (in the left-out arm's collection; never trained on in that form):\n\n" + markdown_table(header, body)
    )


def goals(rows: list[dict]) -> str:
    """One line per goal of issues 16 and 27: met or missed, by how much, per fold."""

    def verdict(name: str, values: dict[str, float], limit: float) -> str:
        worst = max(values, key=values.get)
        met = all(v <= limit for v in values.values())
        per_arm = ", ".join(f"{arm} {v:.2f}" for arm, v in values.items())
        state = "met" if met else f"missed (worst: {worst}, {values[worst] / limit:.1f}x the goal)"
        return f"- {name} at most {limit:g}: {per_arm}: **{state}**"

    return "\n".join(
        [
            "Goals (issues 16 and 27):",
            verdict(
                "unseen smoothed prediction median (cm)",
                {r["arm"]: r["unseen"].prediction_cm.median for r in rows},
                GOAL_MEDIAN_CM,
            ),
            verdict("unseen / seen (smoothed medians)", {r["arm"]: r["ratio"] for r in rows}, GOAL_RATIO),
            verdict(
                "imitation / floor, unseen arm as the source",
                {r["arm"]: r["unseen"].imitation_over_floor for r in rows},
                GOAL_IMITATION_OVER_FLOOR,
            ),
        ]
    )


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    bars = {
        "unseen arm, smoothed": [r["unseen"].prediction_cm.median for r in rows],
        "seen arms, smoothed": [r["seen"].prediction_cm.median for r in rows],
        "unseen arm, mean position": [r["unseen"].baselines[MEAN_POSITION].prediction_cm.median for r in rows],
    }
    for i, (label, values) in enumerate(bars.items()):
        ax.bar(x + (i - 1) * 0.27, values, 0.27, label=label)
    save_fold_chart(fig, ax, [r["arm"] for r in rows], "leave one arm out: reading an arm never trained on", path)


def save_fold_chart(fig, ax, folds: list[str], title: str, path: Path) -> None:
    """Finish a bar chart with one group per fold: the goal line, the fold labels, the legend; save it to `path`."""
    import matplotlib.pyplot as plt
    import numpy as np

    ax.axhline(GOAL_MEDIAN_CM, color="k", linestyle="--", linewidth=1, label=f"goal {GOAL_MEDIAN_CM:g} cm")
    ax.set_xticks(np.arange(len(folds)), [f"{arm} left out" for arm in folds])
    ax.set_ylabel("prediction error, median over frames (cm)")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1))  # below the bars: never over one
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="the recipe's OUT folder")
    parser.add_argument("--folds", nargs="+", required=True, metavar="ARM", help="left-out arms, in table order")
    parser.add_argument("--title", default="Unseen-arm benchmark (leave one arm out)")
    parser.add_argument("--command", default=None, help="the command line the section names")
    parser.add_argument("--train-flags", default="", help="the extra lerobot-train flags every fold trained with")
    parser.add_argument(
        "--train-robots", nargs="+", default=SIX_ARMS, metavar="ROBOT", help="a fold's training arms, less its own"
    )
    parser.add_argument(
        "--embodiment",
        default="own",
        choices=["own", "scaled"],
        help="the training arms as robosuite builds them (own) or procedural (scaled: every episode's links rescaled)",
    )
    args = parser.parse_args()
    rows, evals = [], [args.out / "eval" / f"no_{arm}" for arm in args.folds]
    try:  # a missing or damaged metrics.json: one line naming it
        unseen = [EvalMetrics.load(fold / "unseen" / "metrics.json") for fold in evals]
        for arm, fold, metrics in zip(args.folds, evals, unseen, strict=True):
            rows.append(fold_row(arm, metrics, EvalMetrics.load(fold / "seen" / "metrics.json")))
        base = {arm: errors for arm, fold in zip(args.folds, evals, strict=True) if (errors := base_errors(fold))}
    except RtcnError as err:
        parser.error(str(err))
    figure = FIGURES / (re.sub(r"[^a-z0-9]+", "_", args.title.lower()).strip("_") + ".png")
    plot(rows, figure)
    recipe = "the default recipe (regression only, `recipes/train_supervised.sh`)"
    if args.train_flags:
        recipe += f" with `{args.train_flags}`"
    arms = "the other arms" if args.train_robots == SIX_ARMS else f"the other arms of {', '.join(args.train_robots)}"
    procedural = (
        "The training arms are procedural: a collection of their own (`--embodiment scaled`), every episode's links "
        "rescaled, so the seen arms' held-out episodes are procedural arms too. "
        if args.embodiment == "scaled"
        else ""
    )
    times = args.out / "wall_times.md"
    body = "\n\n".join(
        [
            f"Each fold: {recipe} trained on the training episodes of {arms} "
            "(LeRobot's split: the last 10% of each arm held out), the checkpoint with the lowest "
            "held-out error on those arms (`rtcn best-checkpoint`); then `rtcn eval --holdout-robot ARM` on the left-out "
            "arm's held-out episodes onto every target, and `rtcn eval` on the seen arms' held-out episodes. "
            + procedural
            + "Smoothed: the 2 Hz zero-phase low-pass path robot B follows (`--smoothing-hz`); raw: the per-frame "
            "prediction. " + lead_sentence(unseen[0]),
            f"![unseen vs seen](figures/{figure.name})",
            table(rows),
            *([base_table(rows, base)] if base else []),
            goals(rows),
            *(["Wall times:\n\n" + times.read_text().strip()] if times.exists() else []),
        ]
    )
    write_section(args.title, body, command=args.command)
    print(body)


if __name__ == "__main__":
    main()
