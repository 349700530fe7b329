"""Collect domain-randomized, multi-camera episodes of the six arms into one LeRobotDataset v3.

Each (robot, episode) pair draws its own path and randomization from a seed derived from the collection
seed, so results are identical whatever the number of workers, shards or interruptions. Every episode is
written as its own small LeRobotDataset under `ROOT/.parts/` and moved to its final name only once it is
complete, so a kill (even SIGKILL) loses at most the episodes being recorded; each part, and then its new
name, is fsynced, so a power cut loses no more. When every episode of the plan is there, the parts are
joined in plan order with LeRobot's `aggregate_datasets` into ROOT, checked with `rtcn.data.validate`,
flushed and moved into place, and `.parts/` is removed (its plan first: the collection is complete once the
plan is gone). Until then ROOT holds no `meta/info.json`, so neither
LeRobot nor rtcn mistakes it for a dataset; `--resume` continues it.
"""

import contextlib
import fcntl
import json
import multiprocessing as mp
import os
import shutil
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from rtcn import __version__
from rtcn.configs.collect import PARTS_DIR, PLAN_FILE, CollectConfig
from rtcn.data.features import (
    ACTION,
    EEF_IN_VIEW,
    EEF_PIXEL,
    EEF_POS,
    EEF_QUAT,
    EXTRINSICS,
    INTRINSICS,
    ROBOT_INDEX,
    STATE,
    camera_label_key,
    image_key,
    make_features,
)
from rtcn.data.locate import COLLECTION_PATH, is_dataset, read_collection
from rtcn.data.merge import aggregate_into, differing_setting, quiet_progress, tracking_summary
from rtcn.errors import RtcnError
from rtcn.geometry import in_view, project
from rtcn.metrics import error_stats_cm
from rtcn.output_dir import sync_dir, sync_tree
from rtcn.robots import ARM_JOINTS, GRIPPERS, OWN_GRIPPERS, WORKSPACE, robot_index, robot_task
from rtcn.sim.embodiment import draw_link_scales
from rtcn.sim.env import ArmSim
from rtcn.sim.randomization import DomainRandomizer
from rtcn.sim.settings import RandomizeSchedule
from rtcn.sim.trajectory import random_path
from rtcn.workers import worker_count

COLLECTION_META = COLLECTION_PATH
EPISODE_FILE = "rtcn_episode.json"  # in each episode part: its job and tracking error
# Testing aid: "ROBOT:EPISODE:N" (comma-separated) makes the first N attempts at that episode raise.
FAULT_ENV = "RTCN_COLLECT_FAULTS"


@dataclass(frozen=True)
class EpisodeJob:
    robot: str
    episode: int  # index among this robot's episodes

    def seed(self, collection_seed: int) -> int:
        """Per-episode seed: independent of worker count and of which other robots are collected."""
        seq = np.random.SeedSequence([collection_seed, robot_index(self.robot), self.episode])
        return int(seq.generate_state(1)[0])

    def gripper(self, config: "CollectConfig") -> str:
        """The episode's gripper: the arm's own, or with `--grippers mixed` one drawn from its seed."""
        if config.grippers == "own":
            return OWN_GRIPPERS[self.robot]
        seq = np.random.SeedSequence([config.seed, robot_index(self.robot), self.episode, 1])
        return GRIPPERS[np.random.default_rng(seq).integers(len(GRIPPERS))]

    def link_scales(self, config: "CollectConfig") -> list[float] | None:
        """With `--embodiment scaled`, the episode's link scales drawn from its seed (rtcn.sim.embodiment)."""
        if config.embodiment == "own":
            return None
        seq = np.random.SeedSequence([config.seed, robot_index(self.robot), self.episode, 2])
        return draw_link_scales(np.random.default_rng(seq))

    @property
    def name(self) -> str:
        return f"ep_{self.robot}_{self.episode:05d}"

    def __str__(self) -> str:
        return f"{self.robot} episode {self.episode}"


def _split(jobs: list[EpisodeJob], n: int) -> list[list[EpisodeJob]]:
    """Contiguous chunks, so joined chunks keep the robot-major episode order."""
    bounds = np.linspace(0, len(jobs), n + 1).round().astype(int)
    return [jobs[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]


def plan_jobs(config: CollectConfig) -> list[EpisodeJob]:
    """This shard's episodes, robot-major; shards are contiguous slices of the whole plan."""
    jobs = [EpisodeJob(robot, ep) for robot in config.robots for ep in range(config.episodes)]
    return _split(jobs, config.num_shards)[config.shard]


def record_episode(sim: ArmSim, job: EpisodeJob, config: CollectConfig) -> tuple[list[dict], dict[str, float]]:
    """Run one episode in `sim`; return its LeRobot frames and the arm's tracking error, commanded vs achieved
    end-effector position (`rtcn.metrics.error_stats_cm`: mean, median, p95, max in cm)."""
    seed = job.seed(config.seed)
    schedule = RandomizeSchedule.parse(config.randomize)
    frame = sim.reset()
    randomizer = DomainRandomizer(sim.sim, sim.cameras, seed, config.randomize_parts) if schedule.every else None
    targets, gripper = random_path(
        frame.eef_pos, config.frames, config.fps, WORKSPACE, np.random.default_rng(seed), config.motion
    )
    rows, achieved = [], []
    index, task = np.array([robot_index(job.robot)], dtype=np.int64), robot_task(job.robot)
    per_camera = randomizer is not None and randomizer.per_camera
    with sim.before_render(randomizer.show) if per_camera else contextlib.nullcontext():
        for t in range(config.frames):
            if randomizer is not None and schedule.due(t):
                randomizer.randomize()
            frame = sim.step(targets[t], gripper[t])
            achieved.append(frame.eef_pos)
            row = {image_key(cam): frame.images[cam] for cam in sim.cameras}
            row |= {
                STATE: frame.state,
                EEF_POS: frame.eef_pos,
                EEF_QUAT: frame.eef_quat,
                ROBOT_INDEX: index,
                ACTION: np.concatenate([targets[t], [gripper[t]]]).astype(np.float32),
                "task": task,
            }
            row |= camera_labels(frame.eef_pos, sim.camera_geometry(), config.image_size)
            rows.append(row)
    if randomizer is not None:
        randomizer.restore()
    if not np.all(np.isfinite(achieved)):
        raise RtcnError(f"{job}: the simulation went unstable (non-finite end-effector position)")
    return rows, error_stats_cm(np.asarray(achieved), targets)


def camera_labels(
    eef_pos: np.ndarray, geometry: dict[str, tuple[np.ndarray, np.ndarray]], image_size: int
) -> dict[str, np.ndarray]:
    """One frame's camera label features (rtcn.data.features.CAMERA_LABEL_NAMES): for each camera, where the
    end-effector projects, whether that is in the image, and the camera itself."""
    row = {}
    for cam, (intrinsics, extrinsics) in geometry.items():
        pixel, depth = project(np.asarray(eef_pos, dtype=np.float64), intrinsics, extrinsics)
        row[camera_label_key(cam, EEF_PIXEL)] = pixel.astype(np.float32)
        visible = in_view(pixel, depth, image_size, image_size)
        row[camera_label_key(cam, EEF_IN_VIEW)] = np.array([visible], dtype=np.float32)
        row[camera_label_key(cam, INTRINSICS)] = intrinsics.astype(np.float32)
        row[camera_label_key(cam, EXTRINSICS)] = extrinsics.reshape(-1).astype(np.float32)
    return row


def _injected_fault(job: EpisodeJob, attempt: int) -> None:
    for spec in filter(None, os.environ.get(FAULT_ENV, "").split(",")):
        robot, episode, times = spec.split(":")
        if (robot, int(episode)) == (job.robot, job.episode) and attempt < int(times):
            raise RuntimeError(f"fault injected by {FAULT_ENV} (attempt {attempt + 1})")


class _Recorder:
    """Records jobs into finished episode parts under `parts`, keeping one simulator per robot in turn.

    With `write` False each episode is recorded exactly the same way and its frames are dropped: nothing
    is written (the floor `benchmarks/collect_speed.py` measures the writing against)."""

    def __init__(self, config: CollectConfig, parts: Path, verbose: bool = False, write: bool = True):
        self.config, self.parts, self.verbose, self.write, self.sim = config, parts, verbose, write, None

    def record(self, job: EpisodeJob, attempt: int) -> dict[str, Any]:
        """Render and write `job` (see `render` and `save`); return its tracking record."""
        return self.save(job, *self.render(job, attempt))

    def render(self, job: EpisodeJob, attempt: int) -> tuple[list[dict], dict[str, Any]]:
        """Run `job` in this recorder's simulator; return its frames and tracking record, nothing written."""
        config = self.config
        try:
            _injected_fault(job, attempt)
            gripper, scales = job.gripper(config), job.link_scales(config)
            if self.sim is None or (self.sim.robot, self.sim.gripper, self.sim.link_scales) != (
                job.robot,
                gripper,
                scales,
            ):
                self.close()
                self.sim = ArmSim(
                    job.robot,
                    config.cameras,
                    config.image_size,
                    config.fps,
                    kp=config.kp,
                    appearance=config.robot_appearance,
                    mesh_detail=config.mesh_detail,
                    gripper=gripper,
                    link_scales=scales,
                )
            rows, err = record_episode(self.sim, job, config)
        except BaseException:
            self.close()  # a failed episode may leave the simulator in any state: start the next one fresh
            raise
        record = {"robot": job.robot, "episode": job.episode, "gripper": self.sim.gripper}
        if scales is not None:  # the arm of this episode: one scale per arm body, in robosuite's tree order
            record["link_scales"] = self.sim.env.link_scales_used
        return rows, record | err

    def save(self, job: EpisodeJob, rows: list[dict], tracking: dict[str, Any]) -> dict[str, Any]:
        """Write `rows` as the dataset `parts/<job.name>`; on any failure nothing of it is left behind.

        Touches no simulator, so it may run on a thread while the next episode renders."""
        if not self.write:
            return tracking
        tmp = self.parts / f"tmp_{job.name}_{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        try:
            with quiet_progress(self.verbose):
                self._write(rows, tmp)
            (tmp / EPISODE_FILE).write_text(json.dumps(tracking))
            sync_tree(tmp)  # on disk before it gets its name: a power cut cannot keep the name of lost data
            os.replace(tmp, self.parts / job.name)  # the episode exists, complete, or not at all
            sync_dir(self.parts)  # and the new name is on disk too
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return tracking

    def _write(self, rows: list[dict], tmp: Path) -> None:
        from lerobot.configs.video import RGBEncoderConfig
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        config = self.config
        dataset = LeRobotDataset.create(
            config.repo_id,
            fps=config.fps,
            features=make_features(config.cameras, config.image_size),
            root=tmp,
            robot_type="robosuite",
            use_videos=True,
            rgb_encoder=RGBEncoderConfig(vcodec=config.vcodec),
            # Encode frames as they arrive instead of writing PNGs and encoding at save_episode.
            streaming_encoding=True,
            # LeRobot drops a frame (with a warning) when the encoder's queue is full, e.g. on a loaded
            # machine; a queue that holds a whole episode never drops, so video and table stay aligned.
            encoder_queue_maxsize=config.frames + 1,
        )
        try:
            for row in rows:
                dataset.add_frame(row)
            dataset.save_episode()
        finally:
            dataset.finalize()

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None


def _reason(err: BaseException) -> str:
    return f"{type(err).__name__}: {err}".splitlines()[0]


def _watch_parent(parent: int) -> None:
    """Exit when the collecting process is gone (SIGKILL of the parent): no orphan keeps writing."""
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(3)


def _worker(config: CollectConfig, parts: str, conn: Connection, parent: int, verbose: bool, write: bool) -> None:
    """Process entry: receive (job, attempt) pairs, record each, answer ("done", tracking) or ("fail", reason)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides; it sends SIGTERM to stop us

    def stop(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    recorder = _Recorder(config, Path(parts), verbose, write)
    try:
        while (msg := conn.recv()) is not None:
            job, attempt = msg
            try:
                conn.send(("done", recorder.record(job, attempt)))
            except Exception as err:
                conn.send(("fail", _reason(err)))
    except (KeyboardInterrupt, EOFError):
        pass
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a stop that arrives while exiting needs no traceback
        recorder.close()


class _Retry:
    """One retry per episode: the first failure is logged, the second stops the run (resumable)."""

    def __init__(self, done: Callable[[], int], total: int):
        self.failures: dict[EpisodeJob, int] = {}
        self.done, self.total = done, total
        self.stream = sys.stderr  # as it is now: the writer thread hides sys.stderr while it writes

    def failed(self, job: EpisodeJob, reason: str) -> int:
        """Next attempt number for `job`, or raise when it has failed twice."""
        n = self.failures[job] = self.failures.get(job, 0) + 1
        if n >= 2:
            raise RtcnError(
                f"{job} failed twice ({reason}); the {self.done()} of {self.total} finished episodes are kept: "
                "fix the cause and run the same command with --resume"
            )
        tqdm.write(f"rtcn collect: {job} failed ({reason}); retrying it once", file=self.stream)
        return n


def _run_serial(config, jobs, parts, on_done, retry, verbose, write) -> None:
    """Record in this process, writing each episode on a thread while the next one renders: the video
    encoding and parquet writing run beside the simulator instead of after it."""
    recorder = _Recorder(config, parts, verbose, write)
    pending = deque((job, 0) for job in jobs)
    saving: tuple[EpisodeJob, Future] | None = None

    def settle() -> None:
        """Wait for the episode being written; report it, or queue it again (rendered anew) if it failed."""
        nonlocal saving
        (job, future), saving = saving, None
        try:
            on_done(future.result())
        except Exception as err:
            pending.appendleft((job, retry.failed(job, _reason(err))))

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="rtcn-writer") as writer:
        try:
            while pending or saving:
                if not pending:
                    settle()
                    continue
                job, attempt = pending.popleft()
                try:
                    episode = recorder.render(job, attempt)
                except Exception as err:
                    pending.appendleft((job, retry.failed(job, _reason(err))))
                    continue
                if saving:
                    settle()
                saving = job, writer.submit(recorder.save, job, *episode)
        finally:
            if saving:  # interrupted while an episode was being written: let it finish, so it is kept
                with contextlib.suppress(Exception):
                    on_done(saving[1].result())
            recorder.close()


def _run_parallel(config, jobs, parts, on_done, retry, verbose, write) -> None:
    """Workers take one episode at a time over a pipe; a worker that dies is replaced and its episode retried."""
    ctx = mp.get_context("spawn")  # EGL contexts do not survive fork
    pending = deque((job, 0) for job in jobs)
    running: dict[Any, tuple[Any, Connection, tuple[EpisodeJob, int] | None]] = {}  # sentinel -> worker

    def start() -> None:
        ours, theirs = ctx.Pipe()
        # Plain (non-daemon) processes: LeRobot's video encoder may start processes of its own.
        proc = ctx.Process(target=_worker, args=(config, str(parts), theirs, os.getpid(), verbose, write))
        proc.start()
        theirs.close()
        running[proc.sentinel] = (proc, ours, None)
        give(proc.sentinel)

    def give(key) -> None:
        proc, conn, _ = running[key]
        task = pending.popleft() if pending else None
        conn.send(task)
        running[key] = (proc, conn, task)

    clean = False
    try:
        for _ in range(min(config.workers, len(jobs))):
            start()
        while any(task is not None for _, _, task in running.values()):
            conns = {conn: key for key, (_, conn, task) in running.items() if task is not None}
            for ready in wait([*conns, *running]):
                key = conns.get(ready, ready)
                if key not in running:
                    continue  # handled in this round already
                proc, conn, task = running[key]
                try:
                    kind, payload = conn.recv() if ready is conn else ("exit", None)
                except (EOFError, ConnectionResetError):  # the worker died mid-message
                    kind = "exit"
                if kind == "exit":
                    del running[key]
                    proc.join()
                    conn.close()
                    if task is not None:  # died inside an episode (a crash in the simulator or renderer)
                        job, _ = task
                        pending.appendleft((job, retry.failed(job, f"worker process exited with {proc.exitcode}")))
                        start()
                    continue
                job, _ = task
                if kind == "done":
                    on_done(payload)
                else:
                    pending.appendleft((job, retry.failed(job, payload)))
                give(key)
        clean = True
    finally:
        for proc, conn, _ in running.values():
            if proc.is_alive():
                with contextlib.suppress(OSError):
                    conn.send(None)
                if not clean:
                    proc.terminate()  # SIGTERM: the worker drops the episode it is recording
        for proc, conn, _ in running.values():
            proc.join(timeout=30)
            if proc.is_alive():
                proc.kill()
                proc.join()
            conn.close()


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM (a scheduler's stop) ends the run like Ctrl-C: finished episodes stay, the rest is dropped."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(*_):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def _lock(parts: Path) -> Iterator[None]:
    """One collector per root; the kernel drops the lock with the process, even after SIGKILL."""
    with open(parts / "lock", "a") as handle:  # "a": taking the lock changes nothing on disk
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RtcnError(f"another rtcn collect is writing to {parts.parent}; wait for it or stop it") from None
        yield


def _finished_parts(parts: Path, jobs: list[EpisodeJob]) -> dict[EpisodeJob, dict[str, Any]]:
    return {
        job: json.loads((parts / job.name / EPISODE_FILE).read_text()) for job in jobs if (parts / job.name).is_dir()
    }


def _check_plan(parts: Path, config: CollectConfig) -> None:
    """Write the plan on the first run; on a resume, refuse settings that differ from it."""
    plan = parts / PLAN_FILE
    if plan.is_file():
        diff = differing_setting(json.loads(plan.read_text()), config.settings())
        if diff is not None:
            raise RtcnError(f"--resume with different settings: {diff}; repeat the original arguments")
        return
    tmp = plan.with_suffix(".tmp")
    tmp.write_text(json.dumps(config.settings(), indent=2))
    sync_tree(tmp)
    os.replace(tmp, plan)
    sync_dir(parts)


def _check_finished(config: CollectConfig, root: Path) -> None:
    """A resume of a finished collection: the same settings or a clear refusal."""
    recorded = read_collection(root)
    if recorded is None:
        raise RtcnError(f"--resume: {root} is a dataset, but not one `rtcn collect` wrote; choose a new --root")
    wanted = config.settings()
    recorded = {"shard": 0, "num_shards": 1, "episodes": recorded.get("episodes_per_robot")} | {
        k: v for k, v in recorded.items() if k in wanted
    }
    diff = differing_setting(recorded, config.settings())
    if diff is not None:
        raise RtcnError(f"--resume with different settings: {diff}; repeat the original arguments")


def collect_dataset(
    config: CollectConfig,
    show_progress: bool = True,
    resume: bool = False,
    verbose: bool = False,
    write: bool = True,
) -> Path:
    """Collect this shard's episodes (all of them by default) into `config.root`; return the dataset root.

    `write=False` does everything but the writing: the same checks, plan, worker processes, simulators,
    randomization, rendering and frame assembly, each episode's frames dropped once recorded; nothing is
    created under `config.root` (benchmarks/collect_speed.py times this as the floor of a collection).
    """
    config.validate(resume)
    # Unset workers: one per core (the eval's rule); the count that runs is the one meta/rtcn_collection.json records.
    config = replace(config, workers=worker_count(config.workers, len(plan_jobs(config))))
    root = Path(config.root)
    parts = root / PARTS_DIR
    if not write:
        _record_jobs(config, plan_jobs(config), parts, {}, show_progress, verbose, write=False)
        return root
    if resume and is_dataset(root) and not (parts / PLAN_FILE).is_file():
        _check_finished(config, root)
        shutil.rmtree(parts, ignore_errors=True)  # the parts of a run killed after it completed (below)
        print(f"{root} is already complete; nothing to collect", file=sys.stderr)
        return root
    parts.mkdir(parents=True, exist_ok=True)
    with _lock(parts):
        _check_plan(parts, config)
        for stale in parts.glob("tmp_*"):  # episodes that were being written when the last run died
            shutil.rmtree(stale, ignore_errors=True)
        jobs = plan_jobs(config)
        finished = _record_jobs(config, jobs, parts, _finished_parts(parts, jobs), show_progress, verbose)
        tracking = [finished[job] for job in jobs]
        meta = _collection_meta(config, tracking)
        aggregate_into([parts / job.name for job in jobs], config.repo_id, root, meta, verbose)  # validated, synced
        # The collection is complete the moment its plan is gone; the parts left after a kill here are
        # deleted by a resume, which finds a finished dataset.
        (parts / PLAN_FILE).unlink()
        sync_dir(parts)
    shutil.rmtree(parts)
    return root


def _record_jobs(
    config: CollectConfig,
    jobs: list[EpisodeJob],
    parts: Path,
    finished: dict[EpisodeJob, dict[str, Any]],
    show_progress: bool,
    verbose: bool,
    write: bool = True,
) -> dict[EpisodeJob, dict[str, Any]]:
    """Record the jobs not in `finished` (serially or in `config.workers` processes) with one progress bar;
    return `finished` with their tracking records added."""
    todo = [job for job in jobs if job not in finished]
    bar = tqdm(
        total=len(jobs) * config.frames,
        initial=len(finished) * config.frames,
        desc="collect",
        unit="frame",
        disable=not show_progress,
        dynamic_ncols=True,
    )
    bar.set_postfix_str(f"{len(finished)}/{len(jobs)} episodes", refresh=False)

    def on_done(tracking: dict[str, Any]) -> None:
        finished[EpisodeJob(tracking["robot"], tracking["episode"])] = tracking
        bar.set_postfix_str(f"{len(finished)}/{len(jobs)} episodes", refresh=False)
        bar.update(config.frames)

    retry = _Retry(lambda: len(finished), len(jobs))
    run = _run_serial if config.workers == 1 or len(todo) == 1 else _run_parallel
    try:
        with _sigterm_interrupts():
            if todo:
                run(config, todo, parts, on_done, retry, verbose, write)
    except KeyboardInterrupt:
        bar.close()
        if write:
            print(
                f"rtcn collect: stopped; {len(finished)} of {len(jobs)} episodes are kept in {parts}: "
                "run the same command with --resume to finish",
                file=sys.stderr,
            )
        raise
    finally:
        bar.close()
    return finished


def _collection_meta(config: CollectConfig, episode_tracking: list[dict[str, Any]]) -> dict[str, Any]:
    meta = asdict(config)
    del meta["root"]  # a local path: it would go public with the dataset
    meta["episodes_per_robot"] = meta.pop("episodes")
    meta["rtcn_version"] = __version__
    meta["workspace"] = {"low": list(WORKSPACE.low), "high": list(WORKSPACE.high), "frame": "world", "unit": "m"}
    meta["controller"] = {
        "type": "OSC_POSE",
        "input_type": "absolute",
        "input_ref_frame": "world",
        "kp": config.kp,
        "orientation": "held at the home pose (gripper down)",
    }
    # observation.state has 7 joint slots for every arm; the first `arm_joints[robot]` are real, the rest 0.
    meta["arm_joints"] = {robot: ARM_JOINTS[robot] for robot in config.robots}
    meta["tracking_error_cm"] = tracking_summary(episode_tracking)
    meta["episode_tracking_cm"] = episode_tracking
    return meta
