"""Cross-robot imitation eval: watch robot A's episode, predict its end-effector path, replay it on robot B.

For every evaluated source episode and target robot this measures, in cm, the prediction error (predicted
vs A's true path), the imitation error (B's achieved path vs A's true path) and the floor (B replaying
A's true path), plus the same for the baselines; and the embedding alignment between A's video and B's
replay video, and between two cameras of one episode. `run_eval` writes metrics.json and the report.

Every replay on B, the imitation, the floor and the baselines' alike, is commanded the same lead ahead on
its path (rtcn.sim.lead: B's measured controller lag by default), so imitation / floor compares like with
like; the floor at lead 0 is reported beside it, and every error is measured against A's recorded path.
"""

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from rtcn.data.episodes import Episode, load_episode
from rtcn.data.features import EEF_POS
from rtcn.data.index import DatasetIndex, check_robots, read_index
from rtcn.errors import RtcnError
from rtcn.eval.artifacts import write_artifacts
from rtcn.eval.embedding_metrics import alignment_stats
from rtcn.eval.floor_cache import FloorCache, FloorKey
from rtcn.eval.metrics_schema import (
    MEAN_POSITION,
    SUPERVISED,
    UNSMOOTHED,
    Aggregate,
    Alignment,
    BaselineErrors,
    BaselineImitation,
    BaselinePrediction,
    DatasetRecord,
    EmbeddingSummary,
    EpisodeRecord,
    ErrorMatrix,
    ErrorStats,
    ErrorTable,
    EvalMetrics,
    Holdout,
    ImitationAlignment,
    OverallErrors,
    PairEmbedding,
    PairErrors,
    PairRecord,
    PolicyRecord,
    pair_key,
)
from rtcn.eval.smoothing import check_cutoff, smooth_path
from rtcn.metrics import error_stats_cm
from rtcn.policies.tcn.inference import TCNRunner
from rtcn.robots import ROBOTS
from rtcn.runs.checkpoint import Checkpoint, episodes_seen_in_training, load_checkpoint
from rtcn.sim.lead import resolve_lead
from rtcn.sim.replay import ReplayResult, SimPool, replay_trajectory

METRICS_FILE = "metrics.json"


@dataclass
class CrossRobotEvalConfig:
    policy: str  # tcn checkpoint: local folder or Hub repo id (see rtcn.runs.checkpoint.resolve_checkpoint)
    out: Path
    root: Path | None = None  # LeRobot dataset written by `rtcn collect`; or give repo_id alone
    repo_id: str | None = None
    # Source episodes; default: those the policy did not train on (all, if it trained on every one).
    episodes: list[int] | None = None
    sources: list[str] | None = None  # source robots; default: every robot in the chosen episodes
    targets: list[str] = field(default_factory=lambda: list(ROBOTS))
    baseline_policy: str | None = None  # supervised-only checkpoint (tcn_weight=0), local or Hub
    holdout_robot: str | None = None  # leave-one-robot-out: this robot is the only source
    # Low-pass cutoff (Hz) of the predicted path handed to robot B; 0 hands over the raw per-frame path.
    # The raw path is always evaluated too, as the `unsmoothed` baseline.
    smoothing_hz: float = 2.0
    # Frames ahead on its path every replay on robot B is commanded (rtcn.sim.lead); None: each target arm's
    # measured controller lag; 0: the path as it is (uncompensated).
    lead: float | None = None
    device: str = "cpu"


def source_robots(cfg: CrossRobotEvalConfig) -> list[str]:
    """The robots to watch, after checking every robot name the user gave (targets too)."""
    check_robots(cfg.targets)
    if cfg.holdout_robot is not None:
        return check_robots([cfg.holdout_robot])
    return check_robots(cfg.sources) if cfg.sources else list(ROBOTS)


def choose_episodes(cfg: CrossRobotEvalConfig, index: DatasetIndex, trained: set[int]) -> list[int]:
    """The source episodes to evaluate: the given ones, else the held-out ones, else all; of the sources."""
    sources = source_robots(cfg)
    if cfg.episodes:
        candidates = index.check_episodes(list(cfg.episodes))
    else:
        held_out = [ep for ep in range(len(index.robots)) if ep not in trained]
        candidates = held_out or list(range(len(index.robots)))
    episodes = [ep for ep in candidates if index.robots[ep] in sources]
    if not episodes:
        present = sorted(set(index.robots[ep] for ep in candidates))
        raise RtcnError(
            f"no episodes of source robot(s) {', '.join(sources)} among episodes {candidates}; "
            f"their robots: {', '.join(present)}"
        )
    return episodes


class PathErrors:
    """Per-frame errors tagged (kind, source, target), so aggregates pool frames rather than average means."""

    def __init__(self) -> None:
        self._entries: list[tuple[str, str, str | None, np.ndarray, np.ndarray]] = []

    def add(
        self, kind: str, source: str, target: str | None, achieved: np.ndarray, reference: np.ndarray
    ) -> ErrorStats:
        self._entries.append((kind, source, target, achieved, reference))
        return ErrorStats(**error_stats_cm(achieved, reference))

    def pooled(self, kind: str, source: str | None = None, target: str | None = None) -> ErrorStats | None:
        """Stats over every entry of `kind` matching `source` and `target` (None matches any)."""
        picked = [
            (a, r) for k, s, t, a, r in self._entries if k == kind and source in (None, s) and target in (None, t)
        ]
        if not picked:
            return None
        return ErrorStats(
            **error_stats_cm(np.concatenate([a for a, _ in picked]), np.concatenate([r for _, r in picked]))
        )


def _mean_alignment(records: list[Alignment]) -> Alignment | None:
    if not records:
        return None
    return Alignment(
        alignment_error=float(np.mean([r.alignment_error for r in records])),
        kendall_tau=float(np.mean([r.kendall_tau for r in records])),
    )


@dataclass
class EpisodeResult:
    """Arrays one source episode produced, kept for the figures (metrics.json gets only the numbers)."""

    episode: Episode
    predicted: np.ndarray
    embeddings: dict[str, np.ndarray]
    imitations: dict[str, ReplayResult] = field(default_factory=dict)  # target robot -> its imitation


@dataclass
class _EvalContext:
    """What every episode and pair step reads, fixed for the run; plus the errors and alignments they add to."""

    cfg: CrossRobotEvalConfig
    index: DatasetIndex
    runner: TCNRunner
    baseline_runner: TCNRunner | None
    cameras: list[str]
    gripper_cmd: float
    mean_position: np.ndarray
    trained: set[int]
    floors: FloorCache
    leads: dict[str, float]  # target robot -> the lead its replays are commanded with
    sims: SimPool = field(default_factory=SimPool)  # one simulator per target and camera set, reset per replay
    errors: PathErrors = field(default_factory=PathErrors)
    align: dict[tuple, list[Alignment]] = field(default_factory=dict)

    def replay(self, robot: str, path: np.ndarray, render: bool) -> ReplayResult:
        """Robot B follows `path` as `rtcn replay` does, at its lead, with the policy's held gripper command."""
        gripper = np.full(len(path), self.gripper_cmd)
        cameras = self.cameras if render else []
        return replay_trajectory(
            robot,
            path,
            gripper,
            cameras,
            self.index.image_size,
            fps=self.index.fps,
            lead=self.leads[robot],
            pool=self.sims,
        )

    def floor(self, episode: int, target: str, true: np.ndarray, compensated: bool = True) -> np.ndarray:
        """Robot B replaying the true path, at its lead (or at lead 0, uncompensated): the same for every
        policy, so from the (maybe shared) cache."""
        lead = self.leads[target] if compensated else 0.0
        key = FloorKey.of(self.index.repo_id, episode, target, self.index.fps, self.gripper_cmd, lead, true)
        return self.floors.achieved(key, true, self.index.image_size, pool=self.sims)


@dataclass
class _Episode:
    """One source episode's predictions: the policy's (smoothed) path and every baseline's."""

    result: EpisodeResult
    true: np.ndarray
    predictions: dict[str, np.ndarray]  # baseline name -> its path


def _evaluate_episode(ctx: _EvalContext, ep_index: int) -> tuple[EpisodeRecord, _Episode]:
    """Predict the episode's path with the policy and the baselines; score the predictions and cross-view."""
    cfg, index, errors = ctx.cfg, ctx.index, ctx.errors
    ep = load_episode(index.root, ep_index, repo_id=index.repo_id)
    source, true = ep.robot, np.asarray(ep.eef_pos, dtype=np.float64)
    images = {cam: ep.images[cam] for cam in ctx.cameras}
    raw = ctx.runner.predict_eef(images)
    predicted = smooth_path(raw, index.fps, cfg.smoothing_hz)
    predictions = {MEAN_POSITION: np.broadcast_to(ctx.mean_position, true.shape)}
    if cfg.smoothing_hz:
        predictions[UNSMOOTHED] = raw
    if ctx.baseline_runner is not None:
        # Smoothed like the policy's path, so the two compare on equal terms.
        predictions[SUPERVISED] = smooth_path(ctx.baseline_runner.predict_eef(images), index.fps, cfg.smoothing_hz)
    embeddings = {cam: ctx.runner.embed(ep.images[cam], cam) for cam in ctx.cameras}
    record = EpisodeRecord(
        episode=ep_index,
        robot=source,
        frames=len(true),
        seen_in_training=ep_index in ctx.trained,
        prediction_cm=errors.add("prediction", source, None, predicted, true),
        baselines={
            name: BaselinePrediction(errors.add(f"{name}/prediction", source, None, path, true))
            for name, path in predictions.items()
        },
    )
    if len(ctx.cameras) >= 2:
        first, second = ctx.cameras[:2]
        cross = Alignment(**alignment_stats(embeddings[first], embeddings[second]))
        record.embedding[f"{first}_vs_{second}"] = cross
        ctx.align.setdefault(("cross_view",), []).append(cross)
    result = EpisodeResult(episode=ep, predicted=predicted, embeddings=embeddings)
    return record, _Episode(result=result, true=true, predictions=predictions)


def _evaluate_pair(ctx: _EvalContext, episode: _Episode, target: str) -> tuple[PairRecord, ReplayResult]:
    """Robot `target` imitates the predicted path (rendered, to align its video with the source's), replays
    the true path (the floor) and each baseline's path; returns the pair's numbers and the imitation."""
    ep, true, errors = episode.result.episode, episode.true, ctx.errors
    imitation = ctx.replay(target, episode.result.predicted, render=True)
    floor = ctx.floor(ep.index, target, true)
    floor_uncompensated = ctx.floor(ep.index, target, true, compensated=False)
    embeddings = episode.result.embeddings
    alignment = {
        cam: Alignment(**alignment_stats(embeddings[cam], ctx.runner.embed(imitation.images[cam], cam)))
        for cam in ctx.cameras
    }
    mean_align = _mean_alignment(list(alignment.values()))
    ctx.align.setdefault(("imitation", ep.robot, target), []).append(mean_align)
    imitation_cm = errors.add("imitation", ep.robot, target, imitation.achieved, true)
    floor_cm = errors.add("floor", ep.robot, target, floor, true)
    floor_uncompensated_cm = errors.add("floor_uncompensated", ep.robot, target, floor_uncompensated, true)
    baselines = {}
    for name, path in episode.predictions.items():
        achieved = ctx.replay(target, path, render=False).achieved
        baselines[name] = BaselineImitation(errors.add(f"{name}/imitation", ep.robot, target, achieved, true))
    record = PairRecord(
        episode=ep.index,
        source=ep.robot,
        target=target,
        imitation_cm=imitation_cm,
        floor_cm=floor_cm,
        floor_uncompensated_cm=floor_uncompensated_cm,
        baselines=baselines,
        embedding=PairEmbedding(ImitationAlignment(cameras=alignment, mean=mean_align)),
    )
    return record, imitation


def _prepare(
    cfg: CrossRobotEvalConfig, floors: FloorCache
) -> tuple[_EvalContext, list[int], Checkpoint, Checkpoint | None]:
    """Load the dataset index and the checkpoints; choose the episodes and the cameras."""
    index = read_index(cfg.root, cfg.repo_id)
    source_robots(cfg)  # bad robot names, cutoffs and leads fail before the slow checkpoint load
    check_cutoff(index.fps, cfg.smoothing_hz)
    leads = {target: resolve_lead(target, index.fps, cfg.lead) for target in cfg.targets}
    main, runner = load_checkpoint(cfg.policy, cfg.device)
    baseline, baseline_runner = (
        load_checkpoint(cfg.baseline_policy, cfg.device) if cfg.baseline_policy else (None, None)
    )
    # Episodes seen in training, told by content (a shipped checkpoint evaluated on freshly collected
    # episodes, or on a re-collection under its dataset's repo id, has seen none of them; an edited copy of
    # its training data, the ones it kept).
    trained = episodes_seen_in_training(main.train_config, runner.training_stats, index)
    episodes = choose_episodes(cfg, index, trained)
    cameras = [cam for cam in runner.cameras if cam in index.cameras]
    if not cameras:
        raise RtcnError(
            f"the policy reads cameras {', '.join(runner.cameras)}; the dataset has {', '.join(index.cameras)}"
        )
    ctx = _EvalContext(
        cfg=cfg,
        index=index,
        runner=runner,
        baseline_runner=baseline_runner,
        cameras=cameras,
        gripper_cmd=float(runner.policy.config.held_gripper),
        mean_position=runner.training_mean_eef,
        trained=trained,
        floors=floors,
        leads=leads,
    )
    return ctx, episodes, main, baseline


def evaluate(cfg: CrossRobotEvalConfig, floors: FloorCache | None = None) -> tuple[EvalMetrics, EpisodeResult]:
    """Run every (source episode, target robot) pair; return metrics.json's content and the first episode's
    arrays (the report's sample; the others are dropped as they go, to bound memory). `floors` may be shared
    by several evals of one dataset (`rtcn compare`): the true-path replays do not depend on the policy."""
    ctx, episodes, main, baseline = _prepare(cfg, FloorCache() if floors is None else floors)
    sample: EpisodeResult | None = None
    episode_records, pair_records, predictions = [], [], []
    progress = tqdm(total=len(episodes) * len(cfg.targets), desc="eval (episode x target)", unit="pair")
    with ctx.sims:  # the simulators close when the last pair is done, or on an error
        for ep_index in episodes:
            record, episode = _evaluate_episode(ctx, ep_index)
            episode_records.append(record)
            predictions = list(episode.predictions)
            if sample is None:
                sample = episode.result
            for target in cfg.targets:
                pair, imitation = _evaluate_pair(ctx, episode, target)
                pair_records.append(pair)
                if sample is episode.result:
                    sample.imitations[target] = imitation
                progress.update()
    progress.close()

    index, trained = ctx.index, ctx.trained
    sources = sorted({index.robots[ep] for ep in episodes}, key=ROBOTS.index)
    metrics = EvalMetrics(
        config={k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()},
        dataset=DatasetRecord.of(index),
        policy=_policy_record(main, ctx),
        baseline_policy=None if baseline is None else str(baseline.path),
        evaluated_episodes=episodes,
        episodes_seen_in_training=sorted(set(episodes) & trained),
        mean_position_m=ctx.mean_position.tolist(),
        mean_position_source=_mean_position_source(main),
        lead_frames=ctx.leads,
        episodes=episode_records,
        pairs=pair_records,
        aggregate=_aggregate(ctx.errors, ctx.align, sources, cfg.targets, predictions),
    )
    if cfg.holdout_robot is not None:
        metrics.holdout = Holdout(
            robot=cfg.holdout_robot,
            robot_seen_in_training=any(index.robots[ep] == cfg.holdout_robot for ep in trained),
        )
    return metrics, sample


def _policy_record(main: Checkpoint, ctx: _EvalContext) -> PolicyRecord:
    return PolicyRecord(
        path=str(main.path),
        step=main.step,
        selected_by=main.selected_by,
        cameras=ctx.cameras,
        held_gripper=ctx.gripper_cmd,
        train_log=None if main.train_log is None else str(main.train_log),
        log_freq=main.log_freq,
    )


def run_eval(cfg: CrossRobotEvalConfig, floors: FloorCache | None = None) -> EvalMetrics:
    """`rtcn eval`: evaluate, then write OUT/metrics.json, the figures, the videos and report.md/.html."""
    out = Path(cfg.out)
    metrics, sample = evaluate(cfg, floors)
    out.mkdir(parents=True, exist_ok=True)
    metrics.outputs = write_artifacts(metrics, sample, out)
    metrics.save(out / METRICS_FILE)
    return metrics


def _aggregate(
    errors: PathErrors,
    align: dict[tuple, list[Alignment]],
    sources: list[str],
    targets: list[str],
    baselines: list[str],
) -> Aggregate:
    """Pooled-frame stats overall, per source robot and per (source, target) pair, plus the error matrices."""

    def table(source: str | None = None, target: str | None = None) -> dict:
        return {
            "prediction_cm": errors.pooled("prediction", source, target),
            "imitation_cm": errors.pooled("imitation", source, target),
            "floor_cm": errors.pooled("floor", source, target),
            "floor_uncompensated_cm": errors.pooled("floor_uncompensated", source, target),
            "baselines": {
                b: BaselineErrors(
                    errors.pooled(f"{b}/prediction", source, target), errors.pooled(f"{b}/imitation", source, target)
                )
                for b in baselines
            },
        }

    def means(kind: str) -> list[list[float | None]]:
        return [[getattr(errors.pooled(kind, s, t), "mean", None) for t in targets] for s in sources]

    overall = OverallErrors(**table())
    overall.imitation_over_floor = overall.imitation_cm.mean / max(overall.floor_cm.mean, 1e-9)
    imitations = [r for key, records in align.items() if key[0] == "imitation" for r in records]
    return Aggregate(
        overall=overall,
        by_source={s: ErrorTable(**table(s)) for s in sources},
        by_pair={
            pair_key(s, t): PairErrors(
                imitation_cm=errors.pooled("imitation", s, t),
                floor_cm=errors.pooled("floor", s, t),
                floor_uncompensated_cm=errors.pooled("floor_uncompensated", s, t),
                baselines={b: errors.pooled(f"{b}/imitation", s, t) for b in baselines},
                embedding=_mean_alignment(align.get(("imitation", s, t), [])),
            )
            for s in sources
            for t in targets
        },
        matrix=ErrorMatrix(
            sources=sources,
            targets=targets,
            imitation_mean_cm=means("imitation"),
            floor_mean_cm=means("floor"),
            baselines={b: means(f"{b}/imitation") for b in baselines},
        ),
        embedding=EmbeddingSummary(
            source_vs_imitation=_mean_alignment(imitations),
            cross_view=_mean_alignment(align.get(("cross_view",), [])),
        ),
    )


def _mean_position_source(main: Checkpoint) -> str:
    """metrics.json's account of the mean-position baseline: the policy's own training mean."""
    trained_on = (main.train_config or {}).get("dataset", {}).get("repo_id", "unnamed")
    return (
        f"policy target_mean: the {EEF_POS} mean of the dataset it trained on ({trained_on}; LeRobot's dataset "
        "stats, held-out split included), whatever dataset is evaluated"
    )
