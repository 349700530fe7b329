"""One row per eval run (policy x episode set), for comparing policies in docs/RESULTS.md.

The prediction and imitation columns say which path they measure: the one robot B is handed (smoothed at
the runs' `--smoothing-hz`, or raw when it is 0) and, beside it, the raw per-frame prediction (the
`unsmoothed` baseline), so a reader of RESULTS never has to guess which of the two a number is. The alignment
columns are over the pairs each eval rendered (its `--render`), and say so.
"""

from rtcn.errors import RtcnError
from rtcn.eval.metrics_schema import MEAN_POSITION, UNSMOOTHED, EvalMetrics, OverallErrors
from rtcn.eval.report import markdown_table


def _smoothing_hz(runs: dict[str, EvalMetrics]) -> float:
    """The one smoothing cutoff of every run: a table whose columns mix cutoffs would mislabel some of them."""
    cutoffs = {label: float(m.config["smoothing_hz"]) for label, m in runs.items()}
    if len(set(cutoffs.values())) > 1:
        raise RtcnError(f"runs were evaluated at different --smoothing-hz, one table cannot label them: {cutoffs}")
    return next(iter(cutoffs.values()), 0.0)


def header(smoothing_hz: float) -> list[str]:
    """The table's columns; `smoothed` names the cutoff, and with smoothing off the headline is the raw path."""
    handed = f"smoothed {smoothing_hz:g} Hz" if smoothing_hz else "raw"
    raw = ["prediction mean, raw (cm)", "imitation mean, raw (cm)"] if smoothing_hz else []
    return [
        "policy",
        "sources",
        "episodes",
        f"prediction median, {handed} (cm)",
        f"prediction mean, {handed} (cm)",
        f"imitation mean, {handed} (cm)",
        *raw,
        "floor mean (cm)",
        "floor at lead 0 (cm)",
        f"imitation / floor, {handed}",
        "mean-position prediction (cm)",
        "alignment error (rendered pairs)",
        "Kendall's tau (rendered pairs)",
    ]


def _raw(overall: OverallErrors, smoothing_hz: float) -> list[float]:
    if not smoothing_hz:
        return []
    raw = overall.baselines[UNSMOOTHED]
    return [raw.prediction_cm.mean, raw.imitation_cm.mean]


def summary_row(label: str, metrics: EvalMetrics) -> list[object]:
    """The headline numbers of one `run_eval` result, in `header`'s order."""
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
        *_raw(overall, float(metrics.config["smoothing_hz"])),
        overall.floor_cm.mean,
        overall.floor_uncompensated_cm.mean,
        overall.imitation_over_floor,
        overall.baselines[MEAN_POSITION].prediction_cm.mean,
        float("nan") if embedding is None else embedding.alignment_error,
        float("nan") if embedding is None else embedding.kendall_tau,
    ]


def comparison_table(runs: dict[str, EvalMetrics]) -> str:
    """Markdown table of label -> metrics (as `run_eval` returns them), all at one smoothing cutoff."""
    return markdown_table(header(_smoothing_hz(runs)), [summary_row(label, m) for label, m in runs.items()])
