"""One row per eval run (policy x episode set), for comparing policies in docs/RESULTS.md."""

from rtcn.eval.report import markdown_table

HEADER = [
    "policy",
    "sources",
    "episodes",
    "prediction median (cm)",
    "prediction mean (cm)",
    "imitation mean (cm)",
    "floor mean (cm)",
    "imitation / floor",
    "mean-position prediction (cm)",
    "alignment error",
    "Kendall's tau",
]


def summary_row(label: str, metrics: dict) -> list[object]:
    """The headline numbers of one `run_eval` result."""
    agg = metrics["aggregate"]
    overall, embedding = agg["overall"], agg["embedding"]["source_vs_imitation"] or {}
    sources = (
        metrics["holdout"]["robot"] + " (held out)" if "holdout" in metrics else ", ".join(agg["matrix"]["sources"])
    )
    return [
        label,
        sources,
        len(metrics["evaluated_episodes"]),
        overall["prediction_cm"]["median"],
        overall["prediction_cm"]["mean"],
        overall["imitation_cm"]["mean"],
        overall["floor_cm"]["mean"],
        overall["imitation_over_floor"],
        overall["mean_position_prediction_cm"]["mean"],
        embedding.get("alignment_error", float("nan")),
        embedding.get("kendall_tau", float("nan")),
    ]


def comparison_table(runs: dict[str, dict]) -> str:
    """Markdown table of label -> metrics (as `run_eval` returns them)."""
    return markdown_table(HEADER, [summary_row(label, m) for label, m in runs.items()])
