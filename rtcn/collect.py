"""Collect domain-randomized, multi-camera episodes of the four arms into one LeRobotDataset v3.

Each (robot, episode) pair draws its own path and randomization from a seed derived from the collection
seed, so results are identical whatever the number of workers. Workers write their own part datasets,
merged at the end with LeRobot's `aggregate_datasets`.
"""

import json
import multiprocessing as mp
import os
import queue as queue_mod
import shutil
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from rtcn import __version__
from rtcn.data.features import ACTION, EEF_POS, EEF_QUAT, ROBOT_INDEX, STATE, image_key, make_features
from rtcn.errors import RtcnError, check_choice, check_positive
from rtcn.hub_access import check_repo_id
from rtcn.robots import ROBOTS, WORKSPACE, robot_index, robot_task
from rtcn.sim.cameras import CAMERAS
from rtcn.sim.env import DEFAULT_KP, ArmSim
from rtcn.sim.randomization import DomainRandomizer, RandomizeSchedule
from rtcn.sim.trajectory import MotionConfig, random_path

COLLECTION_META = "meta/rtcn_collection.json"
PARTS_DIR = ".parts"
TRACKING_FILE = "rtcn_tracking.json"


@dataclass
class CollectConfig:
    """Everything that determines a collection; saved next to the dataset as meta/rtcn_collection.json."""

    root: Path
    repo_id: str
    robots: list[str] = field(default_factory=lambda: list(ROBOTS))
    episodes: int = 20  # per robot
    frames: int = 120
    cameras: list[str] = field(default_factory=lambda: ["front", "side"])
    image_size: int = 128
    randomize: str = "every-frame"
    seed: int = 0
    workers: int = 1
    fps: int = 20
    kp: float = DEFAULT_KP
    motion: MotionConfig = field(default_factory=MotionConfig)

    def validate(self) -> None:
        for robot in self.robots:
            check_choice("robot", robot, ROBOTS)
        if not self.robots:
            raise RtcnError(f"no robots given; valid: {', '.join(ROBOTS)}")
        for cam in self.cameras:
            check_choice("camera", cam, list(CAMERAS))
        if len(set(self.cameras)) != len(self.cameras) or not self.cameras:
            raise RtcnError(f"cameras must be distinct and non-empty, got {self.cameras}")
        for name in ("episodes", "frames", "image_size", "workers", "fps", "kp"):
            check_positive(f"--{name.replace('_', '-')}", getattr(self, name))
        RandomizeSchedule.parse(self.randomize)
        check_repo_id(self.repo_id)
        root = Path(self.root)
        if root.exists() and (not root.is_dir() or any(root.iterdir())):
            raise RtcnError(f"--root {root} exists and is not empty; choose a new folder (resume is not supported yet)")
        parent = next(p for p in [root, *root.parents] if p.exists())
        if not parent.is_dir() or not os.access(parent, os.W_OK):
            raise RtcnError(f"--root {root} is not writable ({parent} denies writing)")


@dataclass(frozen=True)
class EpisodeJob:
    robot: str
    episode: int  # index among this robot's episodes

    def seed(self, collection_seed: int) -> int:
        """Per-episode seed: independent of worker count and of which other robots are collected."""
        seq = np.random.SeedSequence([collection_seed, robot_index(self.robot), self.episode])
        return int(seq.generate_state(1)[0])


def plan_jobs(config: CollectConfig) -> list[EpisodeJob]:
    return [EpisodeJob(robot, ep) for robot in config.robots for ep in range(config.episodes)]


def record_episode(sim: ArmSim, job: EpisodeJob, config: CollectConfig) -> tuple[list[dict], dict[str, float]]:
    """Run one episode in `sim`; return its LeRobot frames and the arm's tracking error (cm)."""
    seed = job.seed(config.seed)
    schedule = RandomizeSchedule.parse(config.randomize)
    frame = sim.reset()
    randomizer = DomainRandomizer(sim.sim, sim.cameras, seed) if schedule.every else None
    targets, gripper = random_path(
        frame.eef_pos, config.frames, config.fps, WORKSPACE, np.random.default_rng(seed), config.motion
    )
    rows, achieved = [], []
    index, task = np.array([robot_index(job.robot)], dtype=np.int64), robot_task(job.robot)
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
        rows.append(row)
    if randomizer is not None:
        randomizer.restore()
    err = np.linalg.norm(np.asarray(achieved) - targets, axis=1) * 100
    return rows, {"mean_cm": float(err.mean()), "p95_cm": float(np.percentile(err, 95))}


def _write_jobs(
    config: CollectConfig, jobs: list[EpisodeJob], root: Path, progress: Callable[[], None]
) -> dict[str, list[dict[str, float]]]:
    """Record `jobs` into a new dataset at `root`; finalize always runs so finished episodes stay loadable."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset.create(
        config.repo_id,
        fps=config.fps,
        features=make_features(config.cameras, config.image_size),
        root=root,
        robot_type="robosuite",
        use_videos=True,
        # Encode frames as they arrive instead of writing PNGs and encoding at save_episode: 4x less writing time.
        streaming_encoding=True,
    )
    tracking: dict[str, list[dict[str, float]]] = {}
    sim: ArmSim | None = None
    try:
        for job in jobs:
            if sim is None or sim.robot != job.robot:
                if sim is not None:
                    sim.close()
                sim = ArmSim(job.robot, config.cameras, config.image_size, config.fps, kp=config.kp)
            rows, err = record_episode(sim, job, config)
            for row in rows:
                dataset.add_frame(row)
            dataset.save_episode()
            tracking.setdefault(job.robot, []).append(err)
            progress()
    finally:
        dataset.clear_episode_buffer()  # a half-recorded episode is dropped, never saved
        dataset.finalize()
        if sim is not None:
            sim.close()
    return tracking


def _worker(config: CollectConfig, jobs: list[EpisodeJob], root: Path, progress: mp.Queue) -> None:
    """Process entry: record `jobs` into the part dataset `root`; tracking errors go to a JSON beside it."""
    try:
        tracking = _write_jobs(config, jobs, root, lambda: progress.put(1))
    except KeyboardInterrupt:
        return
    (root / TRACKING_FILE).write_text(json.dumps(tracking))


def _split(jobs: list[EpisodeJob], n: int) -> list[list[EpisodeJob]]:
    """Contiguous chunks, so the merged dataset keeps the robot-major episode order."""
    bounds = np.linspace(0, len(jobs), n + 1).round().astype(int)
    return [jobs[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]


def collect_dataset(config: CollectConfig, show_progress: bool = True) -> Path:
    """Collect `config.episodes` episodes per robot into `config.root`; return the dataset root."""
    config.validate()
    root = Path(config.root)
    jobs = plan_jobs(config)
    bar = tqdm(total=len(jobs), desc="collect episodes", unit="ep", disable=not show_progress)
    tracking: dict[str, list[dict[str, float]]] = {}
    try:
        if config.workers == 1:
            tracking = _write_jobs(config, jobs, root, lambda: bar.update(1))
        else:
            tracking = _collect_parallel(config, jobs, root, bar)
    except KeyboardInterrupt:
        print("interrupted: keeping the episodes that finished")
    finally:
        bar.close()
    if not _has_episodes(root):
        shutil.rmtree(root, ignore_errors=True)
        raise RtcnError("no episode finished; nothing was kept")
    _write_collection_meta(config, root, tracking)
    return root


def _collect_parallel(
    config: CollectConfig, jobs: list[EpisodeJob], root: Path, bar: tqdm
) -> dict[str, list[dict[str, float]]]:
    from lerobot.datasets.aggregate import aggregate_datasets

    chunks = _split(jobs, config.workers)
    parts_dir = root.parent / f"{root.name}{PARTS_DIR}"
    parts = [parts_dir / f"part_{i:03d}" for i in range(len(chunks))]
    ctx = mp.get_context("spawn")  # EGL contexts do not survive fork
    progress = ctx.Queue()
    # Plain (non-daemon) processes: LeRobot's video encoder starts processes of its own.
    procs = [
        ctx.Process(target=_worker, args=(config, chunk, part, progress))
        for chunk, part in zip(chunks, parts, strict=True)
    ]
    try:
        for proc in procs:
            proc.start()
        while any(proc.is_alive() for proc in procs) or not progress.empty():
            try:
                bar.update(progress.get(timeout=0.5))
            except queue_mod.Empty:
                continue
    finally:
        for proc in procs:
            proc.join()
    failed = [proc.exitcode for proc in procs if proc.exitcode]
    finished = [p for p in parts if _has_episodes(p)]
    tracking: dict[str, list[dict[str, float]]] = {}
    for part in finished:
        if (part / TRACKING_FILE).exists():
            for robot, errs in json.loads((part / TRACKING_FILE).read_text()).items():
                tracking.setdefault(robot, []).extend(errs)
    if finished:
        aggregate_datasets(
            repo_ids=[config.repo_id] * len(finished), aggr_repo_id=config.repo_id, roots=finished, aggr_root=root
        )
    shutil.rmtree(parts_dir, ignore_errors=True)
    if failed:
        raise RtcnError(f"{len(failed)} collection worker(s) failed (exit codes {failed}); see the log above")
    return tracking


def _has_episodes(root: Path) -> bool:
    info = root / "meta" / "info.json"
    return info.exists() and json.loads(info.read_text()).get("total_episodes", 0) > 0


def _write_collection_meta(config: CollectConfig, root: Path, tracking: dict[str, list[dict[str, float]]]) -> None:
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
    meta["tracking_error_cm"] = {
        robot: {
            "mean": float(np.mean([e["mean_cm"] for e in errs])),
            "p95": float(np.mean([e["p95_cm"] for e in errs])),
        }
        for robot, errs in tracking.items()
    }
    (root / COLLECTION_META).write_text(json.dumps(meta, indent=2))
