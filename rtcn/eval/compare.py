"""One row per eval run (policy x episode set), for comparing policies in docs/RESULTS.md."""

from rtcn.eval.metrics_schema import MEAN_POSITION, EvalMetrics
from rtcn.eval.report import markdown_table

HEADER = [
    "policy",
    "sources",
    "episodes",
    "prediction median (cm)",
    "prediction mean (cm)",
    "imitation mean (cm)",
    "floor mean (cm)",
    "floor at lead 0 (cm)",
    "imitation / floor",
    "mean-position prediction (cm)",
    "alignment error",
    "Kendall's tau",
]


def summary_row(label: str, metrics: EvalMetrics) -> list[object]:
    """The headline numbers of one `run_eval` result."""
    agg = metrics.aggregate
    overall, embedding = agg.overall, agg.embedding.source_vs_imitation
    sources = metrics.holdout.robot + " (held out)" if metrics.holdout else ", ".join(agg.matrix.sources)
    return [
        label,
        sources,
        len(metrics.evaluated_episodes),
        overall.prediction_cm.median,
        overall.prediction_cm.mean,
        overall.imitation_cm.mean,
        overall.floor_cm.mean,
        overall.floor_uncompensated_cm.mean,
        overall.imitation_over_floor,
        overall.baselines[MEAN_POSITION].prediction_cm.mean,
        float("nan") if embedding is None else embedding.alignment_error,
        float("nan") if embedding is None else embedding.kendall_tau,
    ]


def comparison_table(runs: dict[str, EvalMetrics]) -> str:
    """Markdown table of label -> metrics (as `run_eval` returns them)."""
    return markdown_table(HEADER, [summary_row(label, m) for label, m in runs.items()])
