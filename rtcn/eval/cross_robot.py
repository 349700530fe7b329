"""Cross-robot imitation eval: watch robot A's episode, predict its end-effector path, replay it on robot B.

For every evaluated source episode and target robot this measures, in cm, the prediction error (predicted
vs A's true path), the imitation error (B's achieved path vs A's true path) and the floor (B replaying
A's true path), plus the same for the baselines; and the embedding alignment between A's video and B's
replay video, and between two cameras of one episode. `run_eval` writes metrics.json and the report.

B's imitation is rendered only for the pairs `render` names (by default each source robot's first episode onto
every target: what the report shows); the others replay unrendered, the same physics, so every cm number is
that of a run rendering every pair (`render="all"`), and only their source-vs-imitation alignment is missing.

Every replay on B, the imitation, the floor and the baselines' alike, is commanded the same lead ahead on
its path (rtcn.sim.lead: B's measured controller lag by default), so imitation / floor compares like with
like; the floor at lead 0 is reported beside it, and every error is measured against A's recorded path.

With several workers (by default one per CPU core, at most rtcn.workers.AUTO_WORKERS) the source episodes (each
with all its targets) are spread over that many processes, each with its own policy copy and simulators; their
results are merged in episode order, so metrics.json is the same as from one process.

Each finished step (a source episode's predictions, then each of its pairs) is kept in OUT/partial/ as it
finishes (rtcn.eval.partial); `resume` measures only the steps not there, and the metrics are those of an
uninterrupted run. A source episode whose video does not decode stops the eval (its finished steps kept),
or, with `skip_bad_episodes`, is left out and listed in metrics.json's `skipped_episodes`.
"""

import multiprocessing as mp
import queue
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, fields, replace
from multiprocessing.queues import Queue
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from rtcn.configs.eval import RENDER_ALL, CrossRobotEvalConfig
from rtcn.data.episodes import Episode, EpisodeReader
from rtcn.data.features import EEF_POS
from rtcn.data.index import DatasetIndex, read_index
from rtcn.errors import DamagedFileError, RtcnError, check_positive
from rtcn.eval.artifacts import write_artifacts
from rtcn.eval.embedding_metrics import alignment_stats
from rtcn.eval.floor_cache import FloorCache, FloorKey
from rtcn.eval.metrics_schema import (
    CAUSAL,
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
    RenderedPair,
    SkippedEpisode,
    pair_key,
)
from rtcn.eval.partial import PARTIAL_DIR, PartialResults
from rtcn.eval.smoothing import check_cutoff, smooth_path
from rtcn.metrics import distance_stats, error_stats_cm
from rtcn.policies.tcn.inference import TCNRunner, load_tcn, pixel_errors
from rtcn.robots import ROBOTS, check_robots, check_targets
from rtcn.runs.checkpoint import Checkpoint, episodes_seen_in_training, load_checkpoint
from rtcn.sim.lead import resolve_lead
from rtcn.sim.live_filter import filter_path
from rtcn.sim.replay import ReplayResult, SimPool, replay_trajectory
from rtcn.workers import worker_count

METRICS_FILE = "metrics.json"


def source_robots(cfg: CrossRobotEvalConfig) -> list[str]:
    """The robots to watch, after checking every robot name the user gave (targets too)."""
    check_targets(cfg.targets)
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

    def extend(self, other: "PathErrors") -> None:
        """Append `other`'s entries after this one's, in their order."""
        self._entries.extend(other._entries)

    def to_parts(self) -> tuple[list, dict[str, np.ndarray]]:
        """(tags, arrays): the entries as JSON and arrays, for `from_parts` (rtcn.eval.partial keeps them)."""
        arrays = {}
        for i, (_, _, _, achieved, reference) in enumerate(self._entries):
            arrays |= {f"errors_{i}_achieved": np.asarray(achieved), f"errors_{i}_reference": np.asarray(reference)}
        return [[kind, source, target] for kind, source, target, _, _ in self._entries], arrays

    @classmethod
    def from_parts(cls, tags: list, arrays: dict[str, np.ndarray]) -> "PathErrors":
        errors = cls()
        for i, (kind, source, target) in enumerate(tags):
            errors._entries.append(
                (kind, source, target, arrays[f"errors_{i}_achieved"], arrays[f"errors_{i}_reference"])
            )
        return errors


@dataclass
class _Tally:
    """Per-frame errors and alignments in the order they were added. Pooled stats sum in that order, and
    floating-point sums depend on it: merging every episode's tally in episode order gives the numbers of
    one process whichever worker computed each episode."""

    errors: PathErrors = field(default_factory=PathErrors)
    align: dict[tuple, list[Alignment]] = field(default_factory=dict)

    def merge(self, other: "_Tally") -> None:
        self.errors.extend(other.errors)
        for key, records in other.align.items():
            self.align.setdefault(key, []).extend(records)

    def to_parts(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """(JSON, arrays) that `from_parts` rebuilds it from bit for bit (floats survive JSON exactly)."""
        tags, arrays = self.errors.to_parts()
        align = [[list(key), [record.to_json() for record in records]] for key, records in self.align.items()]
        return {"errors": tags, "align": align}, arrays

    @classmethod
    def from_parts(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> "_Tally":
        align = {tuple(key): [Alignment.from_json(r) for r in records] for key, records in meta["align"]}
        return cls(errors=PathErrors.from_parts(meta["errors"], arrays), align=align)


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
class _EvalPlan:
    """What every episode and pair step reads, fixed for the run, the policies as their folders: picklable,
    so a worker process rebuilds the run's context from it."""

    cfg: CrossRobotEvalConfig
    index: DatasetIndex
    policy_path: Path
    baseline_path: Path | None
    cameras: list[str]
    gripper_cmd: float
    mean_position: np.ndarray
    trained: set[int]
    leads: dict[str, float]  # target robot -> the lead its replays are commanded with
    # Side of the imitation's renders: the size the policy reads them at (its image_size) when that is
    # smaller than the recording, so no pixel is rendered only to be resized away (docs/eval.md).
    render_size: int
    rendered: list[int]  # the source episodes whose imitations are rendered, onto every target (`rendered_episodes`)
    partial: PartialResults  # where every process keeps the steps it finishes


@dataclass
class _EvalContext(_EvalPlan):
    """The plan with the loaded policies, the floor cache and this process's simulators."""

    runner: TCNRunner
    baseline_runner: TCNRunner | None
    floors: FloorCache
    # One simulator per target, with the imitation's cameras (off for the unrendered replays), reset per replay.
    sims: SimPool = field(init=False)
    # (target, point) -> B's unrendered replay of that one point held, at the longest length asked for so far.
    held: dict[tuple, np.ndarray] = field(default_factory=dict)
    reader: EpisodeReader | None = None  # this process's reader of the source episodes, made on first use

    def __post_init__(self) -> None:
        # Without reflections, robot B's video costs about a third less to render (ArmSim; docs/eval.md).
        self.sims = SimPool(self.cameras, self.render_size, reflections=False)

    def episode(self, ep_index: int) -> Episode:
        if self.reader is None:
            self.reader = EpisodeReader(self.index)
        return self.reader.read(ep_index)

    @classmethod
    def load(cls, plan: _EvalPlan, floors: FloorCache) -> "_EvalContext":
        """This process's own copy of the policies (and the baseline's), loaded from the plan's folders."""
        runner = load_tcn(plan.policy_path, plan.cfg.device)
        runner.read_cameras(plan.index.cameras)  # the main process's choice: it depends on these two only
        baseline = None if plan.baseline_path is None else load_tcn(plan.baseline_path, plan.cfg.device)
        if baseline is not None:
            baseline.read_cameras(plan.index.cameras)
        values = {f.name: getattr(plan, f.name) for f in fields(_EvalPlan)}
        return cls(**values, runner=runner, baseline_runner=baseline, floors=floors)

    def plan(self) -> _EvalPlan:
        return _EvalPlan(**{f.name: getattr(self, f.name) for f in fields(_EvalPlan)})

    def replay(self, robot: str, path: np.ndarray, render: bool, lead: float | None = None) -> ReplayResult:
        """Robot B follows `path` as `rtcn replay` does, at its lead, with the policy's held gripper command.
        An unrendered replay of one point held (the mean-position baseline) runs once per target and point,
        at the longest length asked for: a reset arm's first T frames under one held command do not depend
        on the episode or on how many frames follow, so the numbers are those of a replay per pair. `lead`:
        another lead than the target's (0 for a path that is already led, the causal filter's)."""
        if render or not np.all(path == path[0]):
            return self._replay(robot, path, render, self.leads[robot] if lead is None else lead)
        key = (robot, tuple(np.asarray(path[0], dtype=np.float64)))
        if key not in self.held or len(self.held[key]) < len(path):
            self.held[key] = self._replay(robot, path, render=False, lead=self.leads[robot]).achieved
        return ReplayResult(robot=robot, achieved=self.held[key][: len(path)], lead=self.leads[robot], images={})

    def _replay(self, robot: str, path: np.ndarray, render: bool, lead: float) -> ReplayResult:
        gripper = np.full(len(path), self.gripper_cmd)
        cameras = self.cameras if render else []
        return replay_trajectory(
            robot,
            path,
            gripper,
            cameras,
            self.render_size,  # unrendered, the pool's simulator with its cameras off
            fps=self.index.fps,
            lead=lead,
            pool=self.sims,
        )

    def floor(self, episode: int, target: str, true: np.ndarray, compensated: bool = True) -> np.ndarray:
        """Robot B replaying the true path, at its lead (or at lead 0, uncompensated): the same for every
        policy, so from the (maybe shared) cache."""
        lead = self.leads[target] if compensated else 0.0
        key = FloorKey.of(self.index.repo_id, episode, target, self.index.fps, self.gripper_cmd, lead, true)
        return self.floors.achieved(key, true, self.render_size, pool=self.sims)


@dataclass
class _Episode:
    """One source episode's predictions: the policy's (smoothed) path and every baseline's."""

    result: EpisodeResult
    true: np.ndarray
    predictions: dict[str, np.ndarray]  # baseline name -> its path

    @property
    def raw(self) -> np.ndarray:
        """The policy's per-frame path: the `unsmoothed` baseline's, or the predicted one when nothing smooths."""
        return self.predictions.get(UNSMOOTHED, self.result.predicted)


def _evaluate_episode(ctx: _EvalContext, ep: Episode, tally: _Tally) -> tuple[EpisodeRecord, _Episode]:
    """Predict the episode's path with the policy and the baselines; score the predictions and cross-view."""
    cfg, index, errors, ep_index = ctx.cfg, ctx.index, tally.errors, ep.index
    source, true = ep.robot, np.asarray(ep.eef_pos, dtype=np.float64)
    images = {cam: ep.images[cam] for cam in ctx.cameras}
    reading = ctx.runner.read_episode(images, camera_labels=ep.camera_labels)
    raw = reading.eef
    predicted = smooth_path(raw, index.fps, cfg.smoothing_hz)
    predictions = {MEAN_POSITION: np.broadcast_to(ctx.mean_position, true.shape)}
    if cfg.smoothing_hz:
        predictions[UNSMOOTHED] = raw
    # The filtered position (lead 0); each pair replays the filter's commands at its target's lead.
    predictions[CAUSAL] = filter_path(raw, 0.0, cfg.noise_ratio)
    if ctx.baseline_runner is not None:
        # Smoothed like the policy's path, so the two compare on equal terms.
        predictions[SUPERVISED] = smooth_path(
            ctx.baseline_runner.predict_eef(images, camera_labels=ep.camera_labels), index.fps, cfg.smoothing_hz
        )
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
    for cam, distances in pixel_errors(reading.pixels, ep.camera_labels).items():
        record.pixel_px[cam] = ErrorStats(**distance_stats(distances))
    if len(ctx.cameras) >= 2:
        first, second = ctx.cameras[:2]
        cross = Alignment(**alignment_stats(embeddings[first], embeddings[second]))
        record.embedding[f"{first}_vs_{second}"] = cross
        tally.align.setdefault(("cross_view",), []).append(cross)
    result = EpisodeResult(episode=ep, predicted=predicted, embeddings=embeddings)
    return record, _Episode(result=result, true=true, predictions=predictions)


def _evaluate_pair(ctx: _EvalContext, episode: _Episode, target: str, tally: _Tally) -> tuple[PairRecord, ReplayResult]:
    """Robot `target` imitates the predicted path (rendered for a rendered episode, to align its video with the
    source's), replays the true path (the floor) and each baseline's path; returns the pair's numbers and the
    imitation."""
    ep, true, errors = episode.result.episode, episode.true, tally.errors
    render = ep.index in ctx.rendered
    imitation = ctx.replay(target, episode.result.predicted, render=render)
    floor = ctx.floor(ep.index, target, true)
    floor_uncompensated = ctx.floor(ep.index, target, true, compensated=False)
    embedding = None
    if render:
        embeddings = episode.result.embeddings
        alignment = {
            cam: Alignment(**alignment_stats(embeddings[cam], ctx.runner.embed(imitation.images[cam], cam)))
            for cam in ctx.cameras
        }
        mean_align = _mean_alignment(list(alignment.values()))
        tally.align.setdefault(("imitation", ep.robot, target), []).append(mean_align)
        embedding = PairEmbedding(ImitationAlignment(cameras=alignment, mean=mean_align))
    imitation_cm = errors.add("imitation", ep.robot, target, imitation.achieved, true)
    floor_cm = errors.add("floor", ep.robot, target, floor, true)
    floor_uncompensated_cm = errors.add("floor_uncompensated", ep.robot, target, floor_uncompensated, true)
    baselines = {}
    for name, path in episode.predictions.items():
        if name == CAUSAL:  # robot B commanded as the live env commands it: already led, so at lead 0
            led = filter_path(episode.raw, ctx.leads[target], ctx.cfg.noise_ratio)
            achieved = ctx.replay(target, led, render=False, lead=0.0).achieved
        else:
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
        embedding=embedding,
    )
    return record, imitation


def _episode_step(ep_index: int) -> str:
    return f"episode_{ep_index:06d}"


def _pair_step(ep_index: int, target: str) -> str:
    return f"pair_{ep_index:06d}_{target}"


@dataclass
class _KeptEpisode:
    """A source episode's predictions as rtcn.eval.partial kept them: all a pair needs but the frames."""

    record: EpisodeRecord
    tally: _Tally
    true: np.ndarray
    predicted: np.ndarray
    predictions: dict[str, np.ndarray]
    embeddings: dict[str, np.ndarray]

    def save(self, partial: PartialResults) -> None:
        meta, arrays = self.tally.to_parts()
        names, cameras = list(self.predictions), list(self.embeddings)
        meta |= {"record": self.record.to_json(), "predictions": names, "cameras": cameras}
        arrays |= {"true": self.true, "predicted": self.predicted}
        arrays |= {f"prediction_{i}": np.asarray(self.predictions[name]) for i, name in enumerate(names)}
        arrays |= {f"embedding_{i}": self.embeddings[cam] for i, cam in enumerate(cameras)}
        partial.save(_episode_step(self.record.episode), meta, arrays)

    @classmethod
    def load(cls, partial: PartialResults, ep_index: int) -> "_KeptEpisode | None":
        kept = partial.load(_episode_step(ep_index))
        if kept is None:
            return None
        meta, arrays = kept
        return cls(
            record=EpisodeRecord.from_json(meta["record"]),
            tally=_Tally.from_parts(meta, arrays),
            true=arrays["true"],
            predicted=arrays["predicted"],
            predictions={name: arrays[f"prediction_{i}"] for i, name in enumerate(meta["predictions"])},
            embeddings={cam: arrays[f"embedding_{i}"] for i, cam in enumerate(meta["cameras"])},
        )

    def episode(self, ep: Episode) -> _Episode:
        result = EpisodeResult(episode=ep, predicted=self.predicted, embeddings=self.embeddings)
        return _Episode(result=result, true=self.true, predictions=self.predictions)


def _kept_pair(partial: PartialResults, ep_index: int, target: str) -> tuple[PairRecord, _Tally] | None:
    kept = partial.load(_pair_step(ep_index, target))
    if kept is None:
        return None
    meta, arrays = kept
    return PairRecord.from_json(meta["record"]), _Tally.from_parts(meta, arrays)


@dataclass
class _SourceOutcome:
    """What one source episode, with all its targets, adds to the eval; merged in episode order."""

    record: EpisodeRecord | None  # None: skipped
    pairs: list[PairRecord]
    tally: _Tally
    baselines: list[str]  # the baseline names it predicted, in order
    result: EpisodeResult | None  # its arrays, kept for the report's sample only
    floors: dict[str, np.ndarray] = field(default_factory=dict)  # the floors a worker process replayed
    skipped: SkippedEpisode | None = None  # with skip_bad_episodes: why its video could not be read


def _evaluate_source(
    ctx: _EvalContext, ep_index: int, keep_arrays: bool, on_pair: Callable[[], object]
) -> _SourceOutcome:
    """One source episode: its predictions, then every target's pair, each step kept (rtcn.eval.partial) as it
    finishes; the steps an earlier run kept are read back, not measured again, and an episode with every step
    kept is not even decoded. `on_pair` after each pair measured."""
    kept = _KeptEpisode.load(ctx.partial, ep_index)
    todo = [t for t in ctx.cfg.targets if not ctx.partial.has(_pair_step(ep_index, t))]
    episode = None
    if kept is None or todo:
        try:
            ep = ctx.episode(ep_index)
        except DamagedFileError as err:
            if not ctx.cfg.skip_bad_episodes:
                raise
            skipped = SkippedEpisode(
                episode=ep_index, robot=ctx.index.robots[ep_index], file=str(err.path), error=str(err)
            )
            return _SourceOutcome(None, [], _Tally(), [], None, skipped=skipped)
        if kept is None:
            tally = _Tally()
            record, episode = _evaluate_episode(ctx, ep, tally)
            kept = _KeptEpisode(
                record, tally, episode.true, episode.result.predicted, episode.predictions, episode.result.embeddings
            )
            kept.save(ctx.partial)
        else:
            episode = kept.episode(ep)
    tally = _Tally()
    tally.merge(kept.tally)
    pairs = []
    for target in ctx.cfg.targets:
        found = None if target in todo else _kept_pair(ctx.partial, ep_index, target)
        if found is None:
            pair_tally = _Tally()
            pair, imitation = _evaluate_pair(ctx, episode, target, pair_tally)
            meta, arrays = pair_tally.to_parts()
            ctx.partial.save(_pair_step(ep_index, target), {"record": pair.to_json(), **meta}, arrays)
            if keep_arrays:
                episode.result.imitations[target] = imitation
            on_pair()
        else:
            pair, pair_tally = found
        tally.merge(pair_tally)
        pairs.append(pair)
    # The sample needs every target's imitation; one read back was not rendered here (see `_sample`).
    whole = episode is not None and len(episode.result.imitations) == len(ctx.cfg.targets)
    return _SourceOutcome(
        kept.record, pairs, tally, list(kept.predictions), episode.result if keep_arrays and whole else None
    )


def _sample(ctx: _EvalContext, ep_index: int) -> EpisodeResult:
    """The report's sample arrays of episode `ep_index` when the eval did not keep them as it went (its pairs
    were read back on a resume, or the first episode was skipped): decoded again, with each target's imitation
    replayed again as its pair did."""
    episode = _KeptEpisode.load(ctx.partial, ep_index).episode(ctx.episode(ep_index))
    for target in ctx.cfg.targets:
        episode.result.imitations[target] = ctx.replay(target, episode.result.predicted, render=True)
    return episode.result


_WORKER: tuple[_EvalContext, Queue] | None = None  # in a worker process: its context and the pair queue


def _start_worker(plan: _EvalPlan, floors: dict[str, np.ndarray], pairs_done: Queue) -> None:
    """A worker process's initializer: its own policies, simulators and copy of the floor cache."""
    global _WORKER
    # One torch thread per worker: the workers are the parallelism. torch's default (a thread per core) in
    # each of N workers puts N times as many threads as cores on the policy's convolutions, which then wait
    # on each other and on the other workers' simulators and renderers. The numbers do not change: the
    # policy's CPU kernels give the same bits at 1 thread as at the default (tests/test_eval_workers.py
    # compares 1 and 2 workers on the shipped policy; a backbone whose kernels did not would fail there).
    torch.set_num_threads(1)
    _WORKER = (_EvalContext.load(plan, FloorCache.holding(floors)), pairs_done)


def _worker_source(ep_index: int, keep_arrays: bool) -> _SourceOutcome:
    """A worker's task: one source episode, the floors it replayed handed back to the main process's cache."""
    ctx, pairs_done = _WORKER
    outcome = _evaluate_source(ctx, ep_index, keep_arrays, lambda: pairs_done.put(ep_index))
    outcome.floors = ctx.floors.hand_over()
    return outcome


def _in_workers(
    ctx: _EvalContext, episodes: list[int], workers: int, progress: tqdm, sample: int
) -> Iterator[_SourceOutcome]:
    """The source episodes' outcomes from `workers` processes, yielded in episode order as they come in; the
    arrays of episode `sample` kept."""
    spawn = mp.get_context("spawn")  # MuJoCo's EGL contexts and torch do not survive a fork
    pairs_done = spawn.Queue()
    init = (ctx.plan(), ctx.floors.known(), pairs_done)
    pool = ProcessPoolExecutor(workers, mp_context=spawn, initializer=_start_worker, initargs=init)
    try:
        futures: dict[Future, int] = {
            pool.submit(_worker_source, ep, ep == sample): pos for pos, ep in enumerate(episodes)
        }
        arrived: dict[int, _SourceOutcome] = {}
        next_pos = 0
        while next_pos < len(episodes):
            done, _ = wait(futures, timeout=0.5, return_when=FIRST_COMPLETED)
            _drain(pairs_done, progress)
            for future in done:
                arrived[futures.pop(future)] = future.result()  # a worker's error is raised here
            while next_pos in arrived:
                yield arrived.pop(next_pos)
                next_pos += 1
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _drain(pairs_done, progress)
        pairs_done.close()


def _drain(pairs_done: Queue, progress: tqdm) -> None:
    """Advance the progress bar by the pairs the workers finished since the last call."""
    while True:
        try:
            pairs_done.get_nowait()
        except queue.Empty:
            return
        progress.update()


def _outcomes(ctx: _EvalContext, episodes: list[int], workers: int, progress: tqdm) -> Iterator[_SourceOutcome]:
    """Every source episode's outcome, in episode order: those with every step kept read back here, the others
    measured, in `workers` processes when there are several to measure."""
    todo = [ep for ep in episodes if not _all_kept(ctx, ep)]
    workers = min(workers, len(todo))
    if workers > 1:
        measured = _in_workers(ctx, todo, workers, progress, sample=episodes[0])
    else:
        measured = (_evaluate_source(ctx, ep, ep == episodes[0], progress.update) for ep in todo)
    for ep in episodes:
        yield next(measured) if ep in todo else _evaluate_source(ctx, ep, False, progress.update)


def _all_kept(ctx: _EvalContext, ep_index: int) -> bool:
    steps = [_episode_step(ep_index), *(_pair_step(ep_index, t) for t in ctx.cfg.targets)]
    return all(ctx.partial.has(step) for step in steps)


def rendered_episodes(render: str, episodes: list[int], robots: Sequence[str]) -> list[int]:
    """The source episodes whose imitations are rendered: all of them, or (`report`) each source robot's first,
    for the report's alignment table and its sample video (the first evaluated of these)."""
    if render == RENDER_ALL:
        return list(episodes)
    first: dict[str, int] = {}
    for ep in episodes:
        first.setdefault(robots[ep], ep)
    return sorted(first.values())


def render_size(policy_size: int, recorded_size: int) -> int:
    """The imitation's render side: the policy's input size (0: it reads frames as recorded), at most the
    recorded one."""
    return policy_size if 0 < policy_size < recorded_size else recorded_size


def _prepare(
    cfg: CrossRobotEvalConfig, floors: FloorCache, dataset: DatasetIndex | None
) -> tuple[_EvalContext, list[int], Checkpoint, Checkpoint | None]:
    """Open the dataset (unless the command did) and load the checkpoints; choose the episodes, those rendered,
    and the cameras."""
    cfg.validate()
    index = read_index(cfg.root, cfg.repo_id) if dataset is None else dataset
    source_robots(cfg)  # bad robot names, cutoffs, leads and worker counts fail before the slow checkpoint load
    check_cutoff(index.fps, cfg.smoothing_hz)
    if cfg.workers is not None:
        check_positive("--workers", cfg.workers)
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
    cameras = runner.read_cameras(index.cameras)
    if not cameras:
        raise RtcnError(
            f"the policy reads cameras {', '.join(runner.cameras)}; the dataset has {', '.join(index.cameras)}"
        )
    if runner.camera_map:
        read_as = ", ".join(f"{cam} as {policy_cam}" for cam, policy_cam in runner.camera_map.items())
        print(f"rtcn eval: the policy reads cameras {', '.join(runner.cameras)}; it reads {read_as}", file=sys.stderr)
    if baseline_runner is not None:
        baseline_runner.read_cameras(index.cameras)
    ctx = _EvalContext(
        cfg=cfg,
        index=index,
        policy_path=main.path,
        baseline_path=None if baseline is None else baseline.path,
        cameras=cameras,
        gripper_cmd=float(runner.policy.config.held_gripper),
        mean_position=runner.training_mean_eef,
        trained=trained,
        leads=leads,
        render_size=render_size(runner.policy.config.image_size, index.image_size),
        rendered=rendered_episodes(cfg.render, episodes, index.robots),
        # A plan kept before `render` was a setting rendered every pair.
        partial=PartialResults.open(
            cfg.out, _settings(cfg, main, baseline, episodes), cfg.resume, implied={"render": RENDER_ALL}
        ),
        runner=runner,
        baseline_runner=baseline_runner,
        floors=floors,
    )
    return ctx, episodes, main, baseline


def _config_record(cfg: CrossRobotEvalConfig) -> dict[str, Any]:
    """The config as metrics.json records it (paths as strings); `resume` is how it ran, not what it measured."""
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items() if k != "resume"}


def _settings(
    cfg: CrossRobotEvalConfig, main: Checkpoint, baseline: Checkpoint | None, episodes: list[int]
) -> dict[str, Any]:
    """What the kept steps were measured under (OUT/partial/plan.json): every setting but the worker count
    (the numbers do not depend on it) and skip_bad_episodes (a stopped eval resumes with it, a skipping one
    without it once the files are fixed), the checkpoints as resolved and the episodes as chosen."""
    record = {k: v for k, v in _config_record(cfg).items() if k not in ("workers", "skip_bad_episodes")}
    checkpoints = {"policy_path": str(main.path), "baseline_path": None if baseline is None else str(baseline.path)}
    return record | checkpoints | {"evaluated_episodes": episodes}


def evaluate(
    cfg: CrossRobotEvalConfig, floors: FloorCache | None = None, dataset: DatasetIndex | None = None
) -> tuple[EvalMetrics, EpisodeResult | None]:
    """Run every (source episode, target robot) pair; return metrics.json's content and the arrays of the first
    evaluated episode of those rendered (the report's sample; None if every one was skipped; the others are
    dropped as they go, to bound memory). `floors` and `dataset` (cfg's dataset, opened by `read_index`) may be
    shared by several evals of one dataset (`rtcn compare`): the true-path replays do not depend on the policy,
    and the dataset is opened once per command."""
    ctx, chosen, main, baseline = _prepare(cfg, FloorCache() if floors is None else floors, dataset)
    sample: EpisodeResult | None = None
    episode_records, pair_records, predictions, skipped = [], [], [], []
    tally = _Tally()
    total = len(chosen) * len(cfg.targets)
    initial = ctx.partial.finished_pairs()  # kept by the run this one resumes
    workers = worker_count(cfg.workers, len(chosen))
    # Closed on an error too, so the error line starts a line of its own below the bar.
    with tqdm(total=total, initial=initial, desc="eval (episode x target)", unit="pair") as progress, ctx.sims:
        for outcome in _outcomes(ctx, chosen, workers, progress):
            if outcome.skipped is not None:
                skipped.append(outcome.skipped)
                continue
            ctx.floors.add_replayed(outcome.floors)
            tally.merge(outcome.tally)
            episode_records.append(outcome.record)
            pair_records.extend(outcome.pairs)
            predictions = outcome.baselines
            if outcome.result is not None:
                sample = outcome.result
        episodes = [record.episode for record in episode_records]
        if not episodes:
            raise RtcnError(f"every source episode was skipped: none of {chosen} decodes (first: {skipped[0].error})")
        if sample is None:
            shown = [ep for ep in episodes if ep in ctx.rendered]
            sample = _sample(ctx, shown[0]) if shown else None

    index, trained = ctx.index, ctx.trained
    sources = sorted({index.robots[ep] for ep in episodes}, key=ROBOTS.index)
    metrics = EvalMetrics(
        config=_config_record(replace(cfg, workers=workers)),
        dataset=DatasetRecord.of(index),
        policy=_policy_record(main, ctx),
        baseline_policy=None if baseline is None else str(baseline.path),
        evaluated_episodes=episodes,
        skipped_episodes=skipped,
        episodes_seen_in_training=sorted(set(episodes) & trained),
        mean_position_m=ctx.mean_position.tolist(),
        mean_position_source=_mean_position_source(main),
        lead_frames=ctx.leads,
        episodes=episode_records,
        pairs=pair_records,
        rendered_pairs=[RenderedPair(p.episode, p.source, p.target) for p in pair_records if p.embedding is not None],
        aggregate=_aggregate(tally.errors, tally.align, sources, cfg.targets, predictions),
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


def run_eval(
    cfg: CrossRobotEvalConfig, floors: FloorCache | None = None, dataset: DatasetIndex | None = None
) -> EvalMetrics:
    """`rtcn eval`: evaluate, then write OUT/metrics.json, the figures, the videos and report.md/.html."""
    out = Path(cfg.out)
    try:
        metrics, sample = evaluate(cfg, floors, dataset)
    except (RtcnError, KeyboardInterrupt) as err:
        kept = PartialResults(out / PARTIAL_DIR).finished_pairs()
        if not kept:
            raise
        where = f"the {kept} finished pair(s) are kept in {out / PARTIAL_DIR}"
        if isinstance(err, KeyboardInterrupt):
            print(f"rtcn eval: stopped; {where}: run the same command with --resume to finish", file=sys.stderr)
            raise
        skip = " (add --skip-bad-episodes to leave that episode out)" if isinstance(err, DamagedFileError) else ""
        raise RtcnError(f"{err}; {where}: fix that and run the same command with --resume{skip}") from err
    out.mkdir(parents=True, exist_ok=True)
    metrics.outputs = write_artifacts(metrics, sample, out)
    metrics.save(out / METRICS_FILE)
    if not metrics.skipped_episodes:  # else kept: once the files are fixed, --resume measures only those
        PartialResults(out / PARTIAL_DIR).remove()  # metrics.json holds everything the kept steps measured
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
