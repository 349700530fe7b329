"""The adaptation curve: a left-out arm's error against the labelled frames `rtcn adapt` trained on.

    python benchmarks/adapt_curve.py --out OUT --frames 0 10 60 240 --arm UR5e [--title T] [--command C] [--figure F]

Reads OUT/eval/<N>/metrics.json (recipes/adapt_curve.sh: the policy adapted on N labelled frames of the arm, 0 =
not adapted, each watching the same held-out episodes of it), writes the table and the curve (docs/figures/F)
into docs/learning.md.
"""

import argparse
from pathlib import Path

from results import RESULTS_PATH, markdown_table, write_section
from unseen_arm import mean_interval, median_mean, raw_prediction

from rtcn.eval.metrics_schema import MEAN_POSITION, EvalMetrics

GOAL_ONE_EPISODE_CM = 1.0  # issue 40: adapted on one labelled episode, smoothed median at most this


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="the recipe's OUT folder")
    parser.add_argument("--frames", type=int, nargs="+", required=True, help="labelled frame counts, in order")
    parser.add_argument("--arm", required=True, help="the arm adapted to")
    parser.add_argument("--title", default="Adapting to a new arm")
    parser.add_argument("--command", default=None, help="the command line the section names")
    parser.add_argument("--figure", default="adapt_curve.png", help="file name under docs/figures/")
    args = parser.parse_args()
    metrics = {n: EvalMetrics.load(args.out / "eval" / str(n) / "metrics.json") for n in args.frames}
    header = [
        "labelled frames",
        "smoothed prediction, median / mean (cm)",
        "smoothed mean, 95% interval over episodes (cm)",
        "raw, median / mean (cm)",
        "mean-position baseline, median (cm)",
        "episodes watched",
        "checkpoint",
    ]
    rows = []
    for n, m in metrics.items():
        overall = m.aggregate.overall
        rows.append(
            [
                str(n),
                median_mean(overall.prediction_cm),
                mean_interval(m),
                median_mean(raw_prediction(overall)),
                f"{overall.baselines[MEAN_POSITION].prediction_cm.median:.2f}",
                str(len(m.evaluated_episodes)),
                ("adapted" + (f", step {m.policy.step}" if m.policy.step else "")) if n else "not adapted",
            ]
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    xs = [max(n, 1) for n in metrics]  # 0 labelled frames drawn at 1 on the log axis
    ax.plot(xs, [m.aggregate.overall.prediction_cm.median for m in metrics.values()], "o-", label="smoothed median")
    baseline = [m.aggregate.overall.baselines[MEAN_POSITION].prediction_cm.median for m in metrics.values()]
    ax.plot(xs, baseline, "k:", label="mean-position baseline")
    ax.axhline(GOAL_ONE_EPISODE_CM, color="k", linestyle="--", linewidth=1, label="goal, one episode")
    ax.set_xscale("log")
    ax.set_xticks(xs, [str(n) for n in metrics])
    ax.set_xlabel(f"labelled frames of {args.arm} (rtcn adapt)")
    ax.set_ylabel("prediction error (cm)")
    ax.set_title(f"{args.arm}, held-out episodes")
    ax.legend(fontsize=8)
    fig.tight_layout()
    figure = RESULTS_PATH.parent / "figures" / args.figure
    fig.savefig(figure, dpi=110)
    body = f"![adaptation curve](figures/{figure.name})\n\n" + markdown_table(header, rows)
    write_section(args.title, body, command=args.command, path=RESULTS_PATH.parent / "learning.md")
    print(body)


if __name__ == "__main__":
    main()
