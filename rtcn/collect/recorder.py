"""One episode in the simulator: its frames and camera labels (`record_episode`), and the recorder that keeps a
simulator per robot and writes each episode as a finished part."""

import contextlib
import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from rtcn.collect.plan import EpisodeJob
from rtcn.configs.collect import CollectConfig
from rtcn.data.features import (
    ACTION,
    EEF_IN_VIEW,
    EEF_PIXEL,
    EEF_POS,
    EEF_QUAT,
    EXTRINSICS,
    INTRINSICS,
    JOINT_IN_VIEW,
    JOINT_PIXELS,
    N_ARM_JOINTS,
    ROBOT_INDEX,
    STATE,
    camera_label_key,
    image_key,
    make_features,
)
from rtcn.data.merge import quiet_progress
from rtcn.errors import RtcnError
from rtcn.geometry import in_view, project
from rtcn.metrics import error_stats_cm
from rtcn.output_dir import sync_dir, sync_tree
from rtcn.path_following import PathFault, path_fault
from rtcn.robots import WORKSPACE, robot_index, robot_task
from rtcn.sim.cameras import rig_record
from rtcn.sim.env import ArmSim
from rtcn.sim.randomization import DomainRandomizer
from rtcn.sim.settings import RandomizeSchedule
from rtcn.sim.trajectory import random_path

EPISODE_FILE = "rtcn_episode.json"  # in each episode part: its job and tracking error
# Testing aid: "ROBOT:EPISODE:N" (comma-separated) makes the first N attempts at that episode raise.
FAULT_ENV = "RTCN_COLLECT_FAULTS"
# Testing aid: "ROBOT:EPISODE:N" (comma-separated) locks the arm's joints in the first N draws of that episode (a
# damping no torque overcomes): an arm that cannot follow its path, for real, in the simulator.
LOCKED_JOINT_ENV = "RTCN_COLLECT_LOCKED_JOINT"
LOCKED_DAMPING = 1e9
# Draws of an episode whose arm does not follow its path (rtcn.path_following) before the run stops. Sawyer
# rescaled, the arm that fails most (about half its first draws: docs/RESULTS.md, "Followed paths"), fails 20 in a
# row about once in a million episodes.
MAX_DRAWS = 20


class PathNotFollowed(RtcnError):
    """One draw of an episode broke a bound of rtcn.path_following: the recorder draws the episode again."""

    def __init__(self, fault: PathFault):
        super().__init__(fault.describe())
        self.fault = fault


class EpisodeNotFollowed(RtcnError):
    """Every one of MAX_DRAWS draws of an episode broke a bound: the run stops (another try draws the same)."""


def record_episode(
    sim: ArmSim, job: EpisodeJob, config: CollectConfig, draw: int = 0, check: bool = True
) -> tuple[list[dict], dict[str, float]]:
    """Run draw `draw` of one episode in `sim`; return its LeRobot frames and the arm's tracking error, commanded
    vs achieved end-effector position (`rtcn.metrics.error_stats_cm`: mean, median, p95, max in cm).

    With `check`, raise PathNotFollowed at the first frame the arm breaks a bound of rtcn.path_following (the
    rest is not rendered); without it, every frame is recorded (benchmarks/path_following.py measures them)."""
    seed = job.seed(config.seed, draw)
    schedule = RandomizeSchedule.parse(config.randomize)
    frame = sim.reset()
    rig = job.rig(config, draw)
    if rig is not None:  # before the randomizer, which jitters the cameras about where they stand now
        sim.place_cameras(rig)
    randomizer = DomainRandomizer(sim.sim, sim.cameras, seed, config.randomize_parts) if schedule.every else None
    targets, gripper = random_path(
        frame.eef_pos, config.frames, config.fps, WORKSPACE, np.random.default_rng(seed), config.motion
    )
    rows, achieved = [], []
    index, task = np.array([robot_index(sim.robot)], dtype=np.int64), robot_task(sim.robot)  # the arm shown
    per_camera = randomizer is not None and randomizer.per_camera
    try:
        with sim.before_render(randomizer.show) if per_camera else contextlib.nullcontext():
            for t in range(config.frames):
                if randomizer is not None and schedule.due(t):
                    randomizer.randomize()
                frame = sim.step(targets[t], gripper[t])
                achieved.append(frame.eef_pos)
                fault = path_fault(np.asarray(achieved), targets[: t + 1], config.fps) if check else None
                if fault is not None:
                    raise PathNotFollowed(fault)
                row = {image_key(cam): frame.images[cam] for cam in sim.cameras}
                row |= {
                    STATE: frame.state,
                    EEF_POS: frame.eef_pos,
                    EEF_QUAT: frame.eef_quat,
                    ROBOT_INDEX: index,
                    ACTION: np.concatenate([targets[t], [gripper[t]]]).astype(np.float32),
                    "task": task,
                }
                row |= camera_labels(frame.eef_pos, sim.camera_geometry(), config.image_size, frame.joint_pos)
                rows.append(row)
    finally:
        if randomizer is not None:
            randomizer.restore()
    if not np.all(np.isfinite(achieved)):
        raise RtcnError(f"{job}: the simulation went unstable (non-finite end-effector position)")
    return rows, error_stats_cm(np.asarray(achieved), targets)


def camera_labels(
    eef_pos: np.ndarray,
    geometry: dict[str, tuple[np.ndarray, np.ndarray]],
    image_size: int,
    joint_pos: np.ndarray,
) -> dict[str, np.ndarray]:
    """One frame's camera label features (rtcn.data.features.CAMERA_LABEL_NAMES and JOINT_LABEL_NAMES): for
    each camera, where the end-effector and each of the arm's joints (`joint_pos`, (J, 3), base first) project,
    whether that is in the image, and the camera itself."""
    row = {}
    for cam, (intrinsics, extrinsics) in geometry.items():
        pixel, depth = project(np.asarray(eef_pos, dtype=np.float64), intrinsics, extrinsics)
        row[camera_label_key(cam, EEF_PIXEL)] = pixel.astype(np.float32)
        visible = in_view(pixel, depth, image_size, image_size)
        row[camera_label_key(cam, EEF_IN_VIEW)] = np.array([visible], dtype=np.float32)
        row[camera_label_key(cam, INTRINSICS)] = intrinsics.astype(np.float32)
        row[camera_label_key(cam, EXTRINSICS)] = extrinsics.reshape(-1).astype(np.float32)
        pixels, shown = np.zeros((N_ARM_JOINTS, 2), np.float32), np.zeros(N_ARM_JOINTS, np.float32)
        joint_pixels, depth = project(joint_pos, intrinsics, extrinsics)
        visible = in_view(joint_pixels, depth, image_size, image_size)
        n = len(joint_pos)
        pixels[:n], shown[:n] = np.where(visible[:, None], joint_pixels, 0.0), visible
        row[camera_label_key(cam, JOINT_PIXELS)] = pixels.reshape(-1)
        row[camera_label_key(cam, JOINT_IN_VIEW)] = shown
    return row


def _named_count(env: str, job: EpisodeJob) -> int:
    """N where the testing aid `env` ("ROBOT:EPISODE:N", comma-separated) names `job`, else 0."""
    for spec in filter(None, os.environ.get(env, "").split(",")):
        robot, episode, count = spec.split(":")
        if (robot, int(episode)) == (job.robot, job.episode):
            return int(count)
    return 0


def _injected_fault(job: EpisodeJob, attempt: int) -> None:
    if attempt < _named_count(FAULT_ENV, job):
        raise RuntimeError(f"fault injected by {FAULT_ENV} (attempt {attempt + 1})")


@contextlib.contextmanager
def _locked_joint(sim: ArmSim, job: EpisodeJob, draw: int) -> Iterator[None]:
    """Inside, the arm's joints do not move when LOCKED_JOINT_ENV names this draw (a testing aid)."""
    if draw >= _named_count(LOCKED_JOINT_ENV, job):
        yield
        return
    model = sim.sim.model
    dofs = [model.jnt_dofadr[model.joint_name2id(joint)] for joint in sim.env.robots[0].robot_joints]
    damping = model.dof_damping[dofs].copy()
    model.dof_damping[dofs] = LOCKED_DAMPING
    try:
        yield
    finally:
        model.dof_damping[dofs] = damping


class Recorder:
    """Records jobs into finished episode parts under `parts`, keeping one simulator per robot in turn.

    With `write` False each episode is recorded exactly the same way and its frames are dropped: nothing
    is written (the floor `benchmarks/collect_speed.py` measures the writing against)."""

    def __init__(self, config: CollectConfig, parts: Path, verbose: bool = False, write: bool = True):
        self.config, self.parts, self.verbose, self.write, self.sim = config, parts, verbose, write, None

    def record(self, job: EpisodeJob, attempt: int) -> dict[str, Any]:
        """Render and write `job` (see `render` and `save`); return its tracking record."""
        return self.save(job, *self.render(job, attempt))

    def render(self, job: EpisodeJob, attempt: int) -> tuple[list[dict], dict[str, Any]]:
        """Run `job` in this recorder's simulator, drawn again while its arm does not follow its path (at most
        MAX_DRAWS draws, then EpisodeNotFollowed); return its frames and tracking record, nothing written."""
        rejected: list[PathFault] = []
        try:
            _injected_fault(job, attempt)
            for draw in range(MAX_DRAWS):
                try:
                    rows, err = self._render_draw(job, draw)
                    break
                except PathNotFollowed as failed:
                    rejected.append(failed.fault)
            else:
                raise EpisodeNotFollowed(
                    f"{job}: the arm did not follow its path in {MAX_DRAWS} draws (the last broke {rejected[-1].check}: "
                    f"{rejected[-1].describe()}); leave {job.robot} out of --robots or collect with another --seed"
                )
        except BaseException:
            self.close()  # a failed episode may leave the simulator in any state: start the next one fresh
            raise
        record = {"robot": job.robot, "episode": job.episode, "gripper": self.sim.gripper}
        if self.sim.robot != job.robot:  # the arm shown is not the plan's (a generated one): its frames name it
            record["arm"] = self.sim.robot
        if self.sim.link_scales is not None:  # the arm of this episode: one scale per arm body, in tree order
            record["link_scales"] = self.sim.env.link_scales_used
        if self.sim.arm_design is not None:  # the generated arm of this episode, enough to build it again
            record["arm_design"] = self.sim.arm_design.record()
        rig = job.rig(self.config, len(rejected))
        if rig is not None:  # where this episode's cameras stood (each frame's pose, jitter included, is in its labels)
            record["rig"] = rig_record(rig)
        record |= {"draws": len(rejected) + 1, "rejected": [fault.record() for fault in rejected]}
        return rows, record | err

    def _render_draw(self, job: EpisodeJob, draw: int) -> tuple[list[dict], dict[str, float]]:
        """One draw of `job`, in a simulator of its arm (kept from the last episode when it is the same arm)."""
        config = self.config
        arm = job.arm(config, draw)
        if self.sim is None or (self.sim.robot, self.sim.gripper, self.sim.link_scales, self.sim.arm_design) != (
            arm.robot,
            arm.gripper,
            arm.link_scales,
            arm.design,
        ):
            self.close()
            self.sim = ArmSim(
                arm.robot,
                config.cameras,
                config.image_size,
                config.fps,
                kp=config.kp,
                appearance=config.robot_appearance,
                mesh_detail=config.mesh_detail,
                gripper=arm.gripper,
                link_scales=arm.link_scales,
                arm_design=arm.design,
            )
        with _locked_joint(self.sim, job, draw):
            return record_episode(self.sim, job, config, draw)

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
