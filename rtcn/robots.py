"""The single-arm manipulators rtcn works with (robosuite's six, then robosuite-models' Arx5 and VX300S), where each
stands at the table, and the world-frame workspace box they all reach."""

import json
import os
from dataclasses import dataclass

import numpy as np

from rtcn.arm_spec import ARM_SPECS_ENV, ArmSpec
from rtcn.errors import RtcnError, check_choice

# Appended, never reordered: a robot's position is its `observation.robot_index` in every dataset written.
# "Generated": a new arm every episode, from random kinematic parameters (rtcn.sim.generated_arm). After these
# come the arms registered from specs (`register_arm`), in the order registered: a list, so that every module's
# import of it sees them.
BUILTIN_ROBOTS: tuple[str, ...] = ("Panda", "Sawyer", "IIWA", "Jaco", "Kinova3", "UR5e", "Arx5", "VX300S", "Generated")
ROBOTS: list[str] = list(BUILTIN_ROBOTS)
GENERATED = "Generated"
# The arms rtcn ships with one model of their own: those measured arm by arm (an arm from a spec replays too).
FIXED_ROBOTS: tuple[str, ...] = tuple(robot for robot in BUILTIN_ROBOTS if robot != GENERATED)
# robosuite's own six arms: what collect, eval, compare and the demo use unless told otherwise (the shipped
# policy and the recipes were made on them). The others come from the robosuite-models package.
DEFAULT_ROBOTS: tuple[str, ...] = BUILTIN_ROBOTS[:6]

# Arm joints of each robot. `observation.state` keeps one shape for every arm (7 joint slots + gripper): an arm
# with fewer joints (UR5e, Arx5, VX300S: 6) fills the slots it has and leaves the rest at 0. The dataset's
# meta/rtcn_collection.json records these counts, so a reader knows which slots are real.
ARM_JOINTS: dict[str, int] = {
    "Panda": 7,
    "Sawyer": 7,
    "IIWA": 7,
    "Jaco": 7,
    "Kinova3": 7,
    "UR5e": 6,
    "Arx5": 6,
    "VX300S": 6,
}

# Each arm's own gripper (robosuite's, or robosuite-models' for its arms). Arx5's UMIGripper takes one command
# per finger: the simulator repeats rtcn's one gripper command to the gripper's size (rtcn.sim.env.ArmSim.step).
OWN_GRIPPERS: dict[str, str] = {
    "Panda": "PandaGripper",
    "Sawyer": "RethinkGripper",
    "IIWA": "Robotiq140Gripper",
    "Jaco": "JacoThreeFingerGripper",
    "Kinova3": "Robotiq85Gripper",
    "UR5e": "Robotiq85Gripper",
    "Arx5": "UMIGripper",
    "VX300S": "AlohaGripper",
}
# `rtcn collect --grippers mixed` gives every episode one of these at random, so which gripper is seen stops
# telling which arm carries it: the six default arms' grippers, so that the episodes' draws stay those of
# collections made before the other arms came.
GRIPPERS: tuple[str, ...] = tuple(sorted({OWN_GRIPPERS[robot] for robot in DEFAULT_ROBOTS}))
# Any gripper an arm can carry (ArmSim's `gripper`).
ALL_GRIPPERS: tuple[str, ...] = tuple(sorted(set(OWN_GRIPPERS.values())))

# Where an arm stands: robosuite's own table placement of the arm, shifted by this (world frame, m) so that it
# reaches every corner of WORKSPACE gripper-down (benchmarks/workspace_reach.py); robosuite's arms: unshifted.
BASE_OFFSETS: dict[str, tuple[float, float, float]] = {"Arx5": (0.4, 0.0, 0.25), "VX300S": (0.2, 0.0, 0.05)}
# Home joint positions replacing the robot model's own, where that one does not hold the gripper down (rtcn holds
# the home pose's orientation throughout).
HOME_QPOS: dict[str, tuple[float, ...]] = {
    "Arx5": (0.0327, 1.8192, 0.8825, -0.6341, 0.0, 0.0),
    "VX300S": (0.0292, 0.0614, 0.4212, 0.0, 1.0884, 0.0),
}
# A gripper's home joint positions replacing its model's own, where that one lies outside the joints' range:
# robosuite-models' UMIGripper starts its slide joints (range -0.045..0 m) at -1.57, and the joint limits would
# fling its fingers back on the first step. Here: fully open.
GRIPPER_HOME_QPOS: dict[str, tuple[float, ...]] = {"UMIGripper": (-0.045, -0.045)}
# A gripper's grip site (the end-effector rtcn commands and records) moved to this position in its parent
# body, where the model's own is not between the fingertips as robosuite's grippers' are: UMIGripper's sits on
# its flange, 22 cm behind the tips of its long fingers, so at the box's floor the fingers would be in the table.
GRIP_SITE_POS: dict[str, tuple[float, float, float]] = {"UMIGripper": (0.0, 0.0, -0.21)}
# An arm's joint attributes replacing its model's: VX300S's (armature 5 kg m^2 at the waist and 1 at the wrist,
# damping 20 and 18.5 N m s at shoulder and elbow) suit robosuite-models' joint position servos; under rtcn's OSC
# they left it centimetres behind its path, at worst more than ten; with these it tracks as the six do.
JOINT_DYNAMICS: dict[str, dict[str, float]] = {"VX300S": {"damping": 0.1, "armature": 0.01}}
# The arms registered from specs (rtcn.arm_spec), by name: rtcn.sim.spec_arm builds them.
SPEC_ARMS: dict[str, ArmSpec] = {}


def register_arm(spec: ArmSpec) -> str:
    """Make the arm of `spec` one of ROBOTS, with its joints, gripper, placement and home in the tables above,
    and export it to ARM_SPECS_ENV for the processes this one starts. Registering the same spec again is a
    no-op; another spec under a taken name is one RtcnError."""
    if spec.name in SPEC_ARMS:
        if SPEC_ARMS[spec.name] != spec:
            raise RtcnError(f"arm {spec.name!r} is registered already with another spec: {SPEC_ARMS[spec.name]}")
        return spec.name
    if spec.name in ROBOTS:
        raise RtcnError(f"arm spec {spec.name!r} names an arm rtcn has; choose another name than {', '.join(ROBOTS)}")
    check_choice(f"gripper of arm spec {spec.name!r}", spec.gripper, ALL_GRIPPERS)
    SPEC_ARMS[spec.name] = spec
    ROBOTS.append(spec.name)
    ARM_JOINTS[spec.name] = spec.joints
    OWN_GRIPPERS[spec.name] = spec.gripper
    if any(spec.base_offset):
        BASE_OFFSETS[spec.name] = spec.base_offset
    if spec.home_qpos is not None:
        HOME_QPOS[spec.name] = spec.home_qpos
    os.environ[ARM_SPECS_ENV] = json.dumps([s.to_record() for s in SPEC_ARMS.values()])
    return spec.name


def register_recorded_arms(records: list) -> list[str]:
    """Register the arm specs a collection recorded (meta/rtcn_collection.json's `arm_specs`)."""
    return [register_arm(ArmSpec.from_record(r, "the collection's recorded arm spec")) for r in records]


def robot_index(name: str) -> int:
    """Stable integer id of a robot: its position in ROBOTS (stored as `observation.robot_index`)."""
    return ROBOTS.index(check_choice("robot", name, ROBOTS))


def check_robots(robots: list[str]) -> list[str]:
    """`robots`, each checked against ROBOTS (one line naming the first unknown one and the valid ones)."""
    return [check_choice("robot", r, ROBOTS) for r in robots]


def check_targets(robots: list[str]) -> list[str]:
    """`robots` as arms that replay a path (robot B): each in FIXED_ROBOTS; Generated is named as what it is."""
    for robot in check_robots(robots):
        if robot == GENERATED:
            raise RtcnError(
                f"robot {GENERATED} is a new arm every episode, with no model of its own to replay a path on; "
                f"choose a target of {', '.join(FIXED_ROBOTS)}"
            )
    return robots


def robot_task(name: str) -> str:
    """Task string of an episode: the robot name comes first, so it is recoverable from the dataset alone."""
    return f"{check_choice('robot', name, ROBOTS)}: random end-effector motion"


def robot_from_task(task: str) -> str:
    """Inverse of `robot_task`."""
    name = task.split(":", 1)[0]
    if name not in ROBOTS:
        raise RtcnError(f"task {task!r} does not name a robot; valid robots: {', '.join(ROBOTS)}")
    return name


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned box in robosuite's world frame (metres) that every arm reaches gripper-down."""

    low: tuple[float, float, float]
    high: tuple[float, float, float]

    def contains(self, p: np.ndarray, tol: float = 0.0) -> bool:
        return bool(np.all(p >= np.asarray(self.low) - tol) and np.all(p <= np.asarray(self.high) + tol))


# Measured with benchmarks/workspace_reach.py (docs/RESULTS.md): all six arms reach every corner of this
# box with the gripper held down to within the static tracking error.
WORKSPACE = Workspace(low=(-0.20, -0.18, 0.90), high=(0.05, 0.20, 1.20))


# The arms the process that started this one registered (ARM_SPECS_ENV): an eval's or a collection's workers.
register_recorded_arms(json.loads(os.environ.get(ARM_SPECS_ENV, "[]")))
