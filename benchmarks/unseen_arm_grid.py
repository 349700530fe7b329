"""The unseen-arm grid: several runs of recipes/unseen_arm.sh (readers x training arms) side by side, fold by fold.

    python benchmarks/unseen_arm_grid.py --title T --folds UR5e Kinova3 Jaco Panda \\
        --runs "keypoint, six arms=outputs/unseen_kp6" "keypoint, eight arms=outputs/unseen_kp8"

Each run is LABEL=OUT, the OUT folder of one recipe run; a fold a run has not evaluated yet is left out of its rows.
Writes one table and one figure into docs/RESULTS.md: unseen and seen arms' errors of every set-up on every fold,
so the set-ups are compared on the same left-out arms (each run's own section has its wall times and goals). A run
on procedural arms (EMBODIMENT=scaled) has its seen arms twice: procedural, and as robosuite builds them.
"""

import argparse
from pathlib import Path

from results import RESULTS_PATH, markdown_table, write_section
from unseen_arm import base_errors, fold_row, median_mean, raw_prediction, save_fold_chart

from rtcn.errors import RtcnError
from rtcn.eval.metrics_schema import MEAN_POSITION, EvalMetrics


def load_runs(runs: dict[str, Path], folds: list[str]) -> list[dict]:
    """One row per (run, fold) that has both evals, in fold order then run order."""
    rows = []
    for arm in folds:
        for label, out in runs.items():
            fold = out / "eval" / f"no_{arm}"
            if (fold / "unseen" / "metrics.json").exists() and (fold / "seen" / "metrics.json").exists():
                unseen, seen = (EvalMetrics.load(fold / part / "metrics.json") for part in ("unseen", "seen"))
                # Procedural training arms: their unscaled originals; else the seen arms are already as built.
                as_built = base_errors(fold) or seen.aggregate.overall
                rows.append({"setup": label, "as_built": as_built} | fold_row(arm, unseen, seen))
    return rows


def table(rows: list[dict]) -> str:
    header = [
        "left-out arm",
        "set-up",
        "unseen: prediction smoothed, median / mean (cm)",
        "unseen: smoothed mean, 95% interval over episodes (cm)",
        "unseen: raw, median / mean (cm)",
        "seen arms: prediction smoothed, median / mean (cm)",
        "seen arms: smoothed mean, 95% interval (cm)",
        "seen arms: raw, median / mean (cm)",
        "seen arms as robosuite builds them: prediction smoothed, median / mean (cm)",
        "unseen / seen (smoothed medians)",
        "unseen: mean-position baseline, median (cm)",
        "episodes (unseen, seen)",
        "checkpoint step",
    ]
    body = [
        [
            r["arm"],
            r["setup"],
            median_mean(r["unseen"].prediction_cm),
            r["unseen_interval"],
            median_mean(raw_prediction(r["unseen"])),
            median_mean(r["seen"].prediction_cm),
            r["seen_interval"],
            median_mean(raw_prediction(r["seen"])),
            median_mean(r["as_built"].prediction_cm),
            f"{r['ratio']:.2f}",
            f"{r['unseen'].baselines[MEAN_POSITION].prediction_cm.median:.2f}",
            f"{r['episodes'][0]}, {r['episodes'][1]}",
            str(r["step"]),
        ]
        for r in rows
    ]
    return markdown_table(header, body)


def plot(rows: list[dict], setups: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folds = list(dict.fromkeys(r["arm"] for r in rows))
    width = 0.8 / len(setups)
    fig, ax = plt.subplots(figsize=(max(6, 2.2 * len(folds)), 4.5))
    for i, setup in enumerate(setups):
        by_arm = {r["arm"]: r for r in rows if r["setup"] == setup}
        x = [j + (i - (len(setups) - 1) / 2) * width for j, arm in enumerate(folds) if arm in by_arm]
        unseen = [by_arm[arm]["unseen"].prediction_cm.median for arm in folds if arm in by_arm]
        seen = [by_arm[arm]["seen"].prediction_cm.median for arm in folds if arm in by_arm]
        ax.bar(x, unseen, width, label=f"{setup}: unseen arm")
        ax.plot(x, seen, "_", color="k", ms=30 * width, mew=2.5, label="seen arms" if i == 0 else None)
    save_fold_chart(fig, ax, folds, "leave one arm out: the set-ups on the same folds (ticks: seen arms)", path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", required=True, metavar="LABEL=OUT", help="recipe runs, in table order")
    parser.add_argument("--folds", nargs="+", required=True, metavar="ARM", help="left-out arms, in table order")
    parser.add_argument("--title", default="Unseen-arm grid: readers x training arms")
    parser.add_argument("--figure", default="unseen_arm_grid.png", help="file name under docs/figures/")
    args = parser.parse_args()
    bad = [spec for spec in args.runs if "=" not in spec]
    if bad:
        parser.error(f"--runs takes LABEL=OUT; got {', '.join(bad)}")
    runs = {label: Path(out) for label, out in (spec.split("=", 1) for spec in args.runs)}
    missing = [str(out) for out in runs.values() if not out.is_dir()]
    if missing:
        parser.error(f"no recipe run at {', '.join(missing)}")
    try:
        rows = load_runs(runs, args.folds)
    except RtcnError as err:  # a damaged metrics.json: one line naming it
        parser.error(str(err))
    if not rows:
        parser.error(f"none of the runs has evaluated a fold of {', '.join(args.folds)}")
    figure = RESULTS_PATH.parent / "figures" / args.figure
    plot(rows, list(runs), figure)
    body = "\n\n".join([f"![set-ups side by side](figures/{figure.name})", table(rows)])
    write_section(args.title, body)
    print(body)


if __name__ == "__main__":
    main()
