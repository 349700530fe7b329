"""The shipped default policy, arm by arm: held-out and fresh episodes of every arm it was trained on.

    python benchmarks/default_policy.py --work outputs/default_policy [--title T]

Reads what `bash recipes/make_default_policy.sh WORK` left: WORK/eval/metrics.json (the held-out episodes of
the training collection, every target) and WORK/eval_fresh/metrics.json (a collection with another seed), and
WORK/train/best_checkpoint.json (the selected step). Writes one table, a row per source arm, into
docs/RESULTS.md and checks issue 16's bar: a smoothed prediction median of at most 1.5 cm on fresh episodes of
every arm.
"""

import argparse
import json
import re
from pathlib import Path

from results import markdown_table, write_section

from rtcn.data.layout import collection_embodiment, read_collection
from rtcn.eval.metrics_schema import MEAN_POSITION, UNSMOOTHED, ErrorStats, ErrorTable, EvalMetrics

GOAL_FRESH_MEDIAN_CM = 1.5  # issue 16: at most 1.5 cm smoothed median on fresh episodes of each arm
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
    if embodiment == "own":
        return "the arms as robosuite builds them"
    return f"every episode's arm with its links rescaled (`--embodiment {embodiment}`)"


def arm_rows(held_out: EvalMetrics, fresh: EvalMetrics) -> tuple[list[list[str]], list[str]]:
    """The table's rows (one per arm, then all arms) and the arms that miss the fresh-episode bar."""
    rows, missed = [], []
    counts = {"held_out": held_out.episodes_per_source(), "fresh": fresh.episodes_per_source()}
    for robot, table in held_out.aggregate.by_source.items():
        fresh_table = fresh.aggregate.by_source[robot]
        if fresh_table.prediction_cm.median > GOAL_FRESH_MEDIAN_CM:
            missed.append(robot)
        rows.append(
            [
                robot,
                f"{counts['held_out'][robot]} / {counts['fresh'][robot]}",
                *_cells(table),
                *_cells(fresh_table),
            ]
        )
    rows.append(["all arms", f"{len(held_out.episodes)} / {len(fresh.episodes)}"])
    rows[-1] += [*_cells(held_out.aggregate.overall), *_cells(fresh.aggregate.overall)]
    return rows, missed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--work", type=Path, required=True, help="WORK_DIR of recipes/make_default_policy.sh")
    parser.add_argument("--title", default="Shipped default policy: every arm, held-out and fresh episodes")
    args = parser.parse_args()
    held_out = EvalMetrics.load(args.work / "eval" / "metrics.json")
    fresh = EvalMetrics.load(args.work / "eval_fresh" / "metrics.json")
    best = json.loads((args.work / "train" / "best_checkpoint.json").read_text())
    rows, missed = arm_rows(held_out, fresh)
    header = ["source arm", "episodes (held-out / fresh)"]
    for name in ("held-out", "fresh"):
        header += [
            f"{name}: prediction smoothed, median / mean",
            f"{name}: raw median",
            f"{name}: mean-position median",
            f"{name}: imitation / floor, means",
        ]
    verdict = (
        f"Every arm meets the bar of at most {GOAL_FRESH_MEDIAN_CM} cm smoothed median on fresh episodes."
        if not missed
        else f"Missing the {GOAL_FRESH_MEDIAN_CM} cm bar on fresh episodes: {', '.join(missed)}."
    )
    body = (
        f"`{held_out.policy.path}` (step {held_out.policy.step}, picked by `rtcn best-checkpoint`: held-out mean "
        f"{best['best']['eef_err_cm']:.2f} cm), watching each arm's held-out episodes of its training collection "
        f"({arms_shown(held_out)}; targets {', '.join(held_out.aggregate.matrix.targets)}) and fresh episodes "
        f"collected with another seed ({arms_shown(fresh)}; targets {', '.join(fresh.aggregate.matrix.targets)}). Errors in cm over every frame of the source arm; "
        f"smoothed = zero-phase low-pass at {held_out.config['smoothing_hz']} Hz (`rtcn eval`'s default), raw = "
        "frame by frame; the mean-position baseline is the policy's training mean.\n\n"
        f"{markdown_table(header, rows)}\n\n{verdict}"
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
