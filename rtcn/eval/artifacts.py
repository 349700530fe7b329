"""Everything `rtcn eval` leaves in OUT/ besides metrics.json: the figures, the videos and the report."""

from pathlib import Path

import numpy as np

from rtcn import video
from rtcn.eval import plots
from rtcn.eval.metrics_schema import CAUSAL, Alignment, ErrorStats, EvalMetrics, OverallErrors, PolicyRecord
from rtcn.eval.report import Figure, Heading, Paragraph, Report, Table, write_report
from rtcn.runs.checkpoint import LOG_FILE
from rtcn.runs.train_log import read_train_log

FIGURES_DIR = "figures"
STATS = ("mean", "median", "p95")


def _fmt(value: float | None, digits: int = 2) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def _stats_row(label: str, stats: ErrorStats | None) -> list[str]:
    return [label, *(_fmt(getattr(stats, k, None)) for k in STATS)]


def _mean(stats: ErrorStats | None) -> str:
    return _fmt(getattr(stats, "mean", None))


def write_figures(metrics: EvalMetrics, result, out: Path) -> dict:
    """Draw every figure into OUT/figures from the metrics and the sample episode's arrays (an
    `EpisodeResult` of a rendered episode; None, when every rendered one was skipped: the heatmaps and the
    loss curves only); returns name -> path relative to OUT."""
    fig_dir = out / FIGURES_DIR
    matrix = metrics.aggregate.matrix
    sources, targets = matrix.sources, matrix.targets
    drawn = {
        "imitation_heatmap": plots.plot_error_heatmap(
            np.array(matrix.imitation_mean_cm, dtype=float),
            sources,
            targets,
            fig_dir / "imitation_heatmap.png",
            "mean imitation error (cm)",
        ),
        "floor_heatmap": plots.plot_error_heatmap(
            np.array(matrix.floor_mean_cm, dtype=float),
            sources,
            targets,
            fig_dir / "floor_heatmap.png",
            "floor: replaying the true path (cm)",
        ),
    }
    if result is not None:
        drawn |= _sample_figures(metrics, result, out)
    train_log = metrics.policy.train_log
    curves = read_train_log(Path(train_log), metrics.policy.log_freq) if train_log else {}
    if curves:
        drawn["losses"] = plots.plot_loss_curves(curves, fig_dir / "losses.png")
    return {name: str(path.relative_to(out)) for name, path in drawn.items()}


def _sample_figures(metrics: EvalMetrics, result, out: Path) -> dict[str, Path]:
    """The sample episode's paths, embedding figures and side-by-side video."""
    fig_dir, targets = out / FIGURES_DIR, metrics.aggregate.matrix.targets
    # The sample's imitator: the first target that is a different robot, if there is one.
    target = next((t for t in targets if t != result.episode.robot), targets[0])
    ep, cam = result.episode, metrics.policy.cameras[0]
    fps = metrics.dataset.fps
    drawn = {
        "paths": plots.plot_paths(
            {
                f"{ep.robot} true": ep.eef_pos,
                "predicted": result.predicted,
                f"{target} imitation": result.imitations[target].achieved,
            },
            fps,
            fig_dir / "paths.png",
            f"episode {ep.index}: {ep.robot} watched, {target} imitates",
        ),
        "pca": plots.plot_embedding_pca(
            result.embeddings[cam], fig_dir / "embedding_pca.png", f"episode {ep.index} ({ep.robot}, {cam})"
        ),
        "similarity": plots.plot_similarity_matrix(
            result.embeddings[cam], fig_dir / "similarity.png", f"episode {ep.index} ({ep.robot}, {cam})"
        ),
    }
    frames = video.side_by_side(
        {
            ep.robot: ep.images[cam],
            # Rendered at the size the policy reads: scaled up to the source's for the side-by-side.
            f"-> {target}": video.resize_frames(result.imitations[target].images[cam], ep.images[cam].shape[1]),
        }
    )
    drawn["video_mp4"], drawn["video_gif"] = video.write_videos(
        frames, out / "side_by_side.mp4", fig_dir / "side_by_side.gif", fps
    )
    return drawn


def _step_phrase(policy: PolicyRecord) -> str:
    """Which training step the eval ran, and why that one."""
    how = {"best_checkpoint.json": "chosen by `rtcn best-checkpoint`", "checkpoints/last": "the run's last"}
    phrase = "step unknown" if policy.step is None else f"step {policy.step}"
    return f"{phrase}, {how[policy.selected_by]}" if policy.selected_by in how else phrase


def build_report(metrics: EvalMetrics, figures: dict) -> Report:
    agg, overall = metrics.aggregate, metrics.aggregate.overall
    baselines = list(overall.baselines)
    report = Report("rtcn cross-robot imitation eval")
    seen = metrics.episodes_seen_in_training
    report.add(
        Paragraph(
            f"Policy `{metrics.policy.path}` ({_step_phrase(metrics.policy)}) "
            f"on dataset `{metrics.dataset.root}`: "
            f"{len(metrics.evaluated_episodes)} source episodes x "
            f"{len(agg.matrix.targets)} target robots. "
            "Errors are Euclidean end-effector distances in cm, pooled over frames."
        )
    )
    if metrics.skipped_episodes:
        listed = "; ".join(f"episode {s.episode} ({s.robot}): {s.error}" for s in metrics.skipped_episodes)
        report.add(
            Paragraph(
                f"Skipped (--skip-bad-episodes): {len(metrics.skipped_episodes)} source episode(s) whose video "
                f"does not decode, in none of the numbers below: {listed}"
            )
        )
    if seen:
        report.add(
            Paragraph(
                f"Caution: {len(seen)} of the evaluated episodes were in the policy's training set, so these "
                "numbers measure fit, not generalisation."
            )
        )
    rows = [
        _stats_row("prediction (predicted vs source's true path)", overall.prediction_cm),
        _stats_row("imitation (target's achieved vs source's true path)", overall.imitation_cm),
        _stats_row("floor (target replays the true path)", overall.floor_cm),
        _stats_row("floor at lead 0 (uncompensated)", overall.floor_uncompensated_cm),
    ]
    for name, errors in overall.baselines.items():
        rows.append(_stats_row(f"{name} baseline: prediction", errors.prediction_cm))
        rows.append(_stats_row(f"{name} baseline: imitation", errors.imitation_cm))
    report.add(Heading("Overall"), Table(["error (cm)", *STATS], rows))
    report.add(Paragraph(f"Imitation error / floor (means): {overall.imitation_over_floor:.2f}."))
    report.add(Paragraph(_lead_phrase(metrics.lead_frames)))
    if CAUSAL in overall.baselines:
        report.add(Paragraph(_live_phrase(overall)))

    header = ["source robot", "prediction", "imitation", "floor", "floor at lead 0"]
    header += [f"{b} {k}" for b in baselines for k in ("prediction", "imitation")]
    rows = [
        [
            src,
            *(_mean(stats) for stats in (s.prediction_cm, s.imitation_cm, s.floor_cm, s.floor_uncompensated_cm)),
            *(_mean(stats) for b in baselines for stats in (s.baselines[b].prediction_cm, s.baselines[b].imitation_cm)),
        ]
        for src, s in agg.by_source.items()
    ]
    report.add(Heading("By source robot (mean cm)"), Table(header, rows))
    if metrics.holdout is not None:
        holdout = metrics.holdout
        note = (
            "It was also in the training set, so this is not a true leave-one-robot-out result."
            if holdout.robot_seen_in_training
            else "The policy never saw this robot during training."
        )
        report.add(
            Heading(f"Leave-one-robot-out: {holdout.robot} as the source"),
            Paragraph(note),
            Table(["source robot", *header[1:]], [r for r in rows if r[0] == holdout.robot]),
        )
    report.add(
        Heading("Source x target"),
        Figure(figures["imitation_heatmap"], "Mean imitation error, source robot (rows) x target robot (columns)"),
        Figure(figures["floor_heatmap"], "Floor: the target robot replaying the source's true path"),
    )
    emb, rendered = agg.embedding, len(metrics.rendered_pairs)
    label = f"source video vs target's imitation video (mean over the {rendered} rendered pair(s))"
    rows = [[label, *_alignment(emb.source_vs_imitation)]]
    if emb.cross_view is not None:
        rows.append(["two cameras of one episode", *_alignment(emb.cross_view)])
    report.add(
        Heading("Embeddings"),
        Paragraph(
            "Nearest-neighbour alignment in embedding space (the TCN paper's measure): alignment error "
            "is the mean |t - nn(t)| / T (0 is perfect), Kendall's tau the rank correlation of the matched "
            "frames (1 is perfect)."
        ),
        Paragraph(_render_phrase(metrics)),
        Table(["video pair", "alignment error", "Kendall's tau"], rows),
    )
    if "paths" not in figures:
        report.add(Heading("Sample episode"), Paragraph("None: every rendered episode was skipped."))
    else:
        report.add(
            Figure(figures["pca"], "3-D PCA of one video's embeddings, coloured by frame"),
            Figure(figures["similarity"], "Frame-by-frame cosine similarity of the same video"),
            Heading("Sample episode"),
            Figure(figures["paths"], "Predicted vs true end-effector path per axis, and the target's imitation"),
            Figure(figures["video_gif"], "Source video (left) and the target robot's imitation (right)"),
            Paragraph(f"Full-resolution video: [{figures['video_mp4']}]({figures['video_mp4']})."),
        )
    report.add(Heading("Training"))
    if "losses" in figures:
        report.add(Figure(figures["losses"], "lerobot-train losses: total, TCN and regression; held-out loss"))
    else:
        report.add(Paragraph(f"No lerobot-train log ({LOG_FILE}) next to the checkpoint: no loss curves."))
    return report


def _render_phrase(metrics: EvalMetrics) -> str:
    """Which pairs the target's imitation was rendered for: the only ones with a video and an alignment."""
    rendered, total = len(metrics.rendered_pairs), len(metrics.pairs)
    if rendered == total:
        return f"The target's imitation was rendered, and aligned with the source video, for all {total} pairs."
    episodes = ", ".join(str(ep) for ep in sorted({p.episode for p in metrics.rendered_pairs}))
    return (
        f"The target's imitation was rendered, and aligned with the source video, for {rendered} of the {total} "
        f"pairs: source episode(s) {episodes or 'none'} (each source robot's first) onto every target. The "
        "others were replayed unrendered, which changes no cm number; `rtcn eval --render all` renders every pair."
    )


def _lead_phrase(leads: dict[str, float]) -> str:
    """Which lead each target's replays were commanded with, for the reader comparing with older reports."""
    each = ", ".join(f"{robot} {lead:g}" for robot, lead in leads.items())
    return (
        f"Every replay on a target (imitation, floor, baselines; the causal one by its filter) was commanded this "
        f"many frames ahead on its "
        f"path, to make up for the arm's controller lag: {each}. The floor at lead 0 is the uncompensated "
        "one; all errors are against the source's recorded path."
    )


def _live_phrase(overall: OverallErrors) -> str:
    """Offline vs live on the same predictions: what `lerobot-eval` (the rtcn_imitation env) would measure."""
    live, offline = overall.baselines[CAUSAL].imitation_cm, overall.imitation_cm
    ratio = f" ({live.mean / offline.mean:.2f}x)" if live and offline and offline.mean > 0 else ""
    return (
        f"Live: the `causal` baseline is what `lerobot-eval --env.type=rtcn_imitation` commands robot B on these "
        f"same predictions, each frame's target filtered from past frames only and led by the filter's velocity "
        f"(rtcn.sim.live_filter); its imitation mean is {_fmt(getattr(live, 'mean', None), 2)} cm against "
        f"{_fmt(getattr(offline, 'mean', None), 2)} cm offline{ratio}, where the whole path is smoothed at once."
    )


def _alignment(stats: Alignment | None) -> list[str]:
    return [_fmt(getattr(stats, "alignment_error", None), 3), _fmt(getattr(stats, "kendall_tau", None), 3)]


def write_artifacts(metrics: EvalMetrics, sample, out: Path) -> dict:
    """Figures, videos, report.md and report.html in `out`; returns the paths, relative to `out`."""
    figures = write_figures(metrics, sample, out)
    md, page = write_report(build_report(metrics, figures), out)
    return {**figures, "report_md": md.name, "report_html": page.name}
