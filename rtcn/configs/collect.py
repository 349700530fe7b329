"""`rtcn collect`'s settings and their checks (rtcn.collect.run.collect_dataset runs them)."""

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from rtcn.data.layout import UNFINISHED_PATH, is_dataset
from rtcn.errors import RtcnError, check_choice, check_positive
from rtcn.robots import DEFAULT_ROBOTS, ROBOTS, register_recorded_arms
from rtcn.sim.cameras import CAMERAS, MAX_RIG_CAMERAS, RIG_CAMERAS
from rtcn.sim.settings import (
    DEFAULT_KP,
    DEFAULT_PARTS,
    MESH_DETAILS,
    ROBOT_APPEARANCES,
    RandomizeSchedule,
    check_parts,
)
from rtcn.sim.trajectory import MotionConfig

# Inside the root: plan.json, lock, one finished dataset per episode, tmp_* being written.
PARTS_DIR, PLAN_FILE = Path(UNFINISHED_PATH).parts
# Settings that do not change the episodes: a resume may use other values.
RUN_ONLY = ("workers",)
# LeRobot's video encoder (libsvtav1) dies with SIGFPE on frames under 25 px; 32 is the smallest size rtcn takes.
MIN_IMAGE_SIZE = 32
VIDEO_CODECS = ("libsvtav1", "h264", "hevc")  # LeRobot's software encoders
GRIPPER_CHOICES = ("own", "mixed")
# How each episode's arm is built: as robosuite builds it; every link rescaled (rtcn.sim.embodiment); a new arm
# generated from random kinematic parameters (rtcn.sim.arm_design); or each episode one of those, in MIX_SHARES.
EMBODIMENTS = ("own", "scaled", "random", "mix")
# `--embodiment mix`: every block of three episodes of an arm holds one of each, in a drawn order, so the arms as
# robosuite builds them (the arms users film) keep a third of the episodes however many are collected.
MIX_BLOCK: tuple[str, ...] = ("own", "scaled", "random")
# Where the cameras stand: the named ones of --cameras (rtcn.sim.cameras.CAMERAS), or every episode K cameras of
# its own, drawn on a shell around the workspace (rtcn.sim.cameras.draw_rig), named rig0 .. rig{K-1}.
CAMERA_RIGS = ("named", "random")
DEFAULT_CAMERAS = ["front", "side"]


@dataclass
class CollectConfig:
    """Everything that determines a collection; saved next to the dataset as meta/rtcn_collection.json."""

    root: Path
    repo_id: str
    robots: list[str] = field(default_factory=lambda: list(DEFAULT_ROBOTS))  # robosuite's six
    episodes: int = 20  # per robot
    frames: int = 120
    cameras: list[str] = field(default_factory=lambda: list(DEFAULT_CAMERAS))
    camera_rig: str = "named"  # or "random": every episode `cameras_per_episode` cameras of its own (CAMERA_RIGS)
    cameras_per_episode: int = 3
    image_size: int = 128
    randomize: str = "every-frame"
    randomize_parts: list[str] = field(default_factory=lambda: list(DEFAULT_PARTS))  # what each randomization redraws
    robot_appearance: str = "rendered"  # or "silhouette": the arm drawn as its mask (rtcn.sim.env)
    mesh_detail: str = "simplified"  # or "full": robosuite's own visual meshes (rtcn.sim.meshes)
    grippers: str = "own"  # or "mixed": each episode's gripper drawn from every arm's own (rtcn.robots.GRIPPERS)
    embodiment: str = "own"  # or "scaled", "random", "mix" (EMBODIMENTS)
    vcodec: str = "libsvtav1"  # LeRobot's default AV1, or h264/hevc (training speed per codec: train_speed.py)
    seed: int = 0
    # Processes the episodes are spread over; None: one per CPU core, at most rtcn.workers.AUTO_WORKERS (the
    # collector records the count it ran with). The episodes do not depend on it.
    workers: int | None = None
    fps: int = 20
    kp: float = DEFAULT_KP
    motion: MotionConfig = field(default_factory=MotionConfig)
    shard: int = 0  # this collection is part `shard` of `num_shards` disjoint parts of the plan
    num_shards: int = 1
    # Arms rtcn does not list, each a spec's record (rtcn.arm_spec.ArmSpec.to_record; `--arm-spec FILE`): recorded
    # with the collection, so every later command knows them; their names go in `robots` like any arm's.
    arm_specs: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.camera_rig == "random" and self.cameras == DEFAULT_CAMERAS:  # a random rig names its own cameras
            self.cameras = list(RIG_CAMERAS[: self.cameras_per_episode])

    def validate(self, resume: bool = False, check_root: bool = True) -> None:
        """Raise one RtcnError naming the first bad setting; `check_root` False leaves the root unchecked. The
        arms of `arm_specs` are registered (rtcn.robots.register_arm) before `robots` is checked."""
        spec_arms = register_recorded_arms(self.arm_specs)
        for name in spec_arms:
            if name not in self.robots:
                raise RtcnError(f"arm spec {name!r} is given but not collected; add {name} to --robots")
        for robot in self.robots:
            check_choice("robot", robot, ROBOTS)
        if not self.robots:
            raise RtcnError(f"no robots given; valid: {', '.join(ROBOTS)}")
        if len(set(self.robots)) != len(self.robots):
            raise RtcnError(f"--robots must be distinct, got {' '.join(self.robots)}")
        check_choice("--camera-rig", self.camera_rig, CAMERA_RIGS)
        if self.camera_rig == "random":
            if not 1 <= self.cameras_per_episode <= MAX_RIG_CAMERAS:
                raise RtcnError(
                    f"--cameras-per-episode must be in 1..{MAX_RIG_CAMERAS}, got {self.cameras_per_episode}"
                )
            if self.cameras != list(RIG_CAMERAS[: self.cameras_per_episode]):
                raise RtcnError(
                    f"--camera-rig random names its cameras {' '.join(RIG_CAMERAS[: self.cameras_per_episode])}; "
                    f"leave out --cameras (got {' '.join(self.cameras)})"
                )
        for cam in self.cameras:
            check_choice("camera", cam, list(CAMERAS) if self.camera_rig == "named" else list(RIG_CAMERAS))
        if len(set(self.cameras)) != len(self.cameras) or not self.cameras:
            raise RtcnError(f"--cameras must be distinct and non-empty, got {' '.join(self.cameras)}")
        for name in ("episodes", "frames", "image_size", "workers", "fps", "kp", "num_shards"):
            if getattr(self, name) is not None:
                check_positive(f"--{name.replace('_', '-')}", getattr(self, name))
        if self.image_size < MIN_IMAGE_SIZE:
            raise RtcnError(
                f"--image-size must be at least {MIN_IMAGE_SIZE} pixels (LeRobot's AV1 video encoder, libsvtav1, "
                f"cannot encode smaller frames), got {self.image_size}"
            )
        if self.seed < 0:
            raise RtcnError(f"--seed must be >= 0 (it seeds numpy's SeedSequence), got {self.seed}")
        if not 0 <= self.shard < self.num_shards:
            raise RtcnError(f"--shard must be in 0..{self.num_shards - 1} for --num-shards {self.num_shards}")
        if self.num_shards > len(self.robots) * self.episodes:
            raise RtcnError(
                f"--num-shards {self.num_shards} is more than the {len(self.robots) * self.episodes} episodes "
                "of the plan; every shard needs at least one"
            )
        RandomizeSchedule.parse(self.randomize)
        check_parts(self.randomize_parts)
        check_choice("--robot-appearance", self.robot_appearance, ROBOT_APPEARANCES)
        check_choice("--mesh-detail", self.mesh_detail, MESH_DETAILS)
        check_choice("--vcodec", self.vcodec, VIDEO_CODECS)
        check_choice("--grippers", self.grippers, GRIPPER_CHOICES)
        check_choice("--embodiment", self.embodiment, EMBODIMENTS)
        from rtcn.hub_access import check_repo_id  # huggingface_hub and httpx: loaded once the rest passed

        check_repo_id(self.repo_id)
        if check_root:
            self._check_root(resume)

    def _check_root(self, resume: bool) -> None:
        root = Path(self.root)
        if resume:
            if not root.is_dir() or not ((root / PARTS_DIR / PLAN_FILE).is_file() or is_dataset(root)):
                raise RtcnError(f"--resume: {root} holds no rtcn collection to continue; drop --resume to start one")
        elif root.exists() and not root.is_dir():
            raise RtcnError(f"--root {root} is a file; choose a new folder for the dataset")
        elif root.exists() and any(root.iterdir()):
            hint = "; add --resume to continue it" if (root / PARTS_DIR / PLAN_FILE).is_file() else ""
            what = "holds a dataset" if is_dataset(root) else "exists and is not empty"
            raise RtcnError(f"--root {root} {what}; choose a new folder{hint}")
        parent = next(p for p in [root, *root.parents] if p.exists())
        if not parent.is_dir() or not os.access(parent, os.W_OK):
            raise RtcnError(f"--root {root} is not writable ({parent} denies writing)")

    def settings(self) -> dict[str, Any]:
        """What a resume must repeat: every setting but the root (a local path) and the worker count."""
        out = asdict(self)
        for key in ("root", *RUN_ONLY):
            del out[key]
        return json.loads(json.dumps(out))  # tuples become lists, as in the JSON file they are compared with
