"""The shipped default policy, arm by arm: held-out and fresh episodes of every arm it was trained on.

    python benchmarks/default_policy.py --work outputs/default_policy [--title T]

Reads what `bash recipes/make_default_policy.sh WORK` left: WORK/eval/metrics.json (the held-out episodes of
the training collection), WORK/eval_fresh/metrics.json (a collection with another seed), WORK/eval_unseen/
metrics.json where the recipe wrote it (arms outside the training set) and WORK/train/best_checkpoint.json (the
selected step). Writes one table into docs/RESULTS.md, a row per source arm, and checks issue 40's goals: on
fresh episodes a smoothed prediction median of at most 0.5 cm over all arms and 1.0 cm on every arm, a raw
median of at most 0.7 cm; on the unseen arms at most 2.0 cm and 1.5x the fresh episodes' median.
"""

import argparse
import json
import re
from pathlib import Path

from results import markdown_table, write_section

from rtcn.data.layout import collection_embodiment, read_collection
from rtcn.eval.metrics_schema import MEAN_POSITION, UNSMOOTHED, ErrorStats, ErrorTable, EvalMetrics

# Issue 40's goals, smoothed prediction medians in cm unless named raw.
GOAL_FRESH_MEDIAN_CM = 0.5  # fresh episodes, all arms
GOAL_FRESH_ARM_MEDIAN_CM = 1.0  # fresh episodes, every arm
GOAL_FRESH_RAW_MEDIAN_CM = 0.7  # fresh episodes, all arms, frame by frame
GOAL_UNSEEN_MEDIAN_CM = 2.0  # the arms outside the training set, all of them
GOAL_UNSEEN_RATIO = 1.5  # ... against the fresh episodes' median
# lerobot-train's finished progress bar, e.g. "Training: 100%|####| 7200/7200 [1:11:42<00:00, 2.06step/s]".
_TRAINED = re.compile(r"Training: 100%\|[^|]*\| (\d+)/\1 \[(?:(\d+):)?(\d+):(\d+)<")


def training_time(log: Path) -> tuple[int, float] | None:
    """(steps, minutes) of the recipe's lerobot-train run, from its own progress bar; None if it did not finish."""
    found = _TRAINED.findall(log.read_text(errors="replace")) if log.is_file() else []
    if not found:
        return None
    steps, hours, minutes, seconds = found[-1]
    return int(steps), int(hours or 0) * 60 + int(minutes) + int(seconds) / 60


def _cells(table: ErrorTable) -> list[str]:
    """Smoothed prediction median / mean, raw median, mean-position median, imitation and floor means (cm)."""

    def pair(stats: ErrorStats) -> str:
        return f"{stats.median:.2f} / {stats.mean:.2f}"

    raw = table.baselines[UNSMOOTHED].prediction_cm
    mean_position = table.baselines[MEAN_POSITION].prediction_cm
    return [
        pair(table.prediction_cm),
        f"{raw.median:.2f}",
        f"{mean_position.median:.2f}",
        f"{table.imitation_cm.mean:.2f} / {table.floor_cm.mean:.2f}",
    ]


def arms_shown(metrics: EvalMetrics) -> str:
    """How the evaluated collection built its arms, from its own record (the recipe trains on procedural arms
    and checks on fresh episodes of the arms as robosuite builds them)."""
    collection = read_collection(Path(metrics.dataset.root)) or {}
    embodiment = collection_embodiment(collection)
    shown = {
        "own": "the arms as robosuite builds them",
        "scaled": "every episode's arm with its links rescaled (`--embodiment scaled`)",
        "random": "generated arms (`--embodiment random`)",
        "mix": "the arms as robosuite builds them, rescaled and generated, mixed (`--embodiment mix`)",
    }
    return shown.get(embodiment, f"`--embodiment {embodiment}`")


def arm_rows(held_out: EvalMetrics, fresh: EvalMetrics) -> list[list[str]]:
    """The table's rows: one per arm of either set (a mixed collection holds generated arms, a fresh one only the
    arms as built: "-" where a set has none of an arm), then all arms."""
    rows = []
    counts = {"held_out": held_out.episodes_per_source(), "fresh": fresh.episodes_per_source()}
    sets = (held_out.aggregate.by_source, fresh.aggregate.by_source)
    for robot in [*sets[0], *(robot for robot in sets[1] if robot not in sets[0])]:
        episodes = " / ".join(str(count.get(robot, "-")) for count in counts.values())
        cells = [_cells(tables[robot]) if robot in tables else ["-"] * 4 for tables in sets]
        rows.append([robot, episodes, *cells[0], *cells[1]])
    rows.append(["all arms", f"{len(held_out.episodes)} / {len(fresh.episodes)}"])
    rows[-1] += [*_cells(held_out.aggregate.overall), *_cells(fresh.aggregate.overall)]
    return rows


def unseen_rows(unseen: EvalMetrics) -> list[list[str]]:
    """Rows for arms the policy never trained on: fresh-episode columns only (there is no held-out split)."""
    counts = unseen.episodes_per_source()
    tables = [*unseen.aggregate.by_source.items(), ("all unseen arms", unseen.aggregate.overall)]
    return [
        [f"{robot} (never trained on)", f"- / {counts.get(robot, len(unseen.episodes))}", *["-"] * 4, *_cells(table)]
        for robot, table in tables
    ]


def goal_lines(fresh: EvalMetrics, unseen: EvalMetrics | None) -> list[str]:
    """Issue 40's goals, each as measured here, met or missed."""

    def verdict(value: float, goal: float, unit: str = " cm") -> str:
        return f"{value:.2f}{unit} ({'met' if value <= goal else 'missed'}; goal at most {goal}{unit})"

    overall = fresh.aggregate.overall
    worst_arm, worst = max(
        ((robot, table.prediction_cm.median) for robot, table in fresh.aggregate.by_source.items()), key=lambda x: x[1]
    )
    lines = [
        f"- fresh episodes, smoothed median over all arms: {verdict(overall.prediction_cm.median, GOAL_FRESH_MEDIAN_CM)}",
        f"- fresh episodes, the worst arm's smoothed median ({worst_arm}): {verdict(worst, GOAL_FRESH_ARM_MEDIAN_CM)}",
        "- fresh episodes, raw median over all arms: "
        f"{verdict(overall.baselines[UNSMOOTHED].prediction_cm.median, GOAL_FRESH_RAW_MEDIAN_CM)}",
    ]
    if unseen is not None:
        median = unseen.aggregate.overall.prediction_cm.median
        lines += [
            f"- unseen arms, smoothed median: {verdict(median, GOAL_UNSEEN_MEDIAN_CM)}",
            f"- unseen arms against fresh episodes: {verdict(median / overall.prediction_cm.median, GOAL_UNSEEN_RATIO, 'x')}",
        ]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--work", type=Path, required=True, help="WORK_DIR of recipes/make_default_policy.sh")
    parser.add_argument("--title", default="Shipped default policy: every arm, held-out and fresh episodes")
    args = parser.parse_args()
    held_out = EvalMetrics.load(args.work / "eval" / "metrics.json")
    fresh = EvalMetrics.load(args.work / "eval_fresh" / "metrics.json")
    best = json.loads((args.work / "train" / "best_checkpoint.json").read_text())
    unseen_path = args.work / "eval_unseen" / "metrics.json"
    unseen = EvalMetrics.load(unseen_path) if unseen_path.is_file() else None
    rows = arm_rows(held_out, fresh) + (unseen_rows(unseen) if unseen else [])
    header = ["source arm", "episodes (held-out / fresh)"]
    for name in ("held-out", "fresh"):
        header += [
            f"{name}: prediction smoothed, median / mean",
            f"{name}: raw median",
            f"{name}: mean-position median",
            f"{name}: imitation / floor, means",
        ]
    body = (
        f"`{held_out.policy.path}` (step {held_out.policy.step}, picked by `rtcn best-checkpoint`: held-out mean "
        f"{best['best']['eef_err_cm']:.2f} cm), watching each arm's held-out episodes of its training collection "
        f"({arms_shown(held_out)}; targets {', '.join(held_out.aggregate.matrix.targets)}) and fresh episodes "
        f"collected with another seed ({arms_shown(fresh)}; targets {', '.join(fresh.aggregate.matrix.targets)})"
        + (
            f", and fresh episodes of {', '.join(unseen.aggregate.by_source)}, arms it never trained on"
            if unseen
            else ""
        )
        + ". Errors in cm over every frame of the source arm; "
        f"smoothed = zero-phase low-pass at {held_out.config['smoothing_hz']} Hz (`rtcn eval`'s default), raw = "
        "frame by frame; the mean-position baseline is the policy's training mean.\n\n"
        f"{markdown_table(header, rows)}\n\nIssue 40's goals:\n\n" + "\n".join(goal_lines(fresh, unseen))
    )
    trained = training_time(args.work / "train" / "train.log")  # where `rtcn train --out WORK/train` saves it
    if trained is not None:
        body += (
            f"\n\nTraining time of the recipe: {trained[0]} steps in {trained[1]:.1f} min on this machine's CPU "
            "(lerobot-train's own progress bar in WORK/train/train.log)."
        )
    print(body)
    print(f"wrote {write_section(args.title, body)}")


if __name__ == "__main__":
    main()
