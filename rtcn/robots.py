"""The six robosuite single-arm manipulators rtcn works with, and the world-frame workspace box they all reach."""

from dataclasses import dataclass

import numpy as np

from rtcn.errors import RtcnError, check_choice

# Appended, never reordered: a robot's position is its `observation.robot_index` in every dataset written.
ROBOTS: tuple[str, ...] = ("Panda", "Sawyer", "IIWA", "Jaco", "Kinova3", "UR5e")

# Arm joints of each robot. `observation.state` keeps one shape for every arm (7 joint slots + gripper): an arm
# with fewer joints (UR5e: 6) fills the slots it has and leaves the rest at 0. The dataset's
# meta/rtcn_collection.json records these counts, so a reader knows which slots are real.
ARM_JOINTS: dict[str, int] = {"Panda": 7, "Sawyer": 7, "IIWA": 7, "Jaco": 7, "Kinova3": 7, "UR5e": 6}

# Each arm's own robosuite gripper; `rtcn collect --grippers mixed` gives every episode one of these at random,
# so which gripper is seen stops telling which arm carries it.
OWN_GRIPPERS: dict[str, str] = {
    "Panda": "PandaGripper",
    "Sawyer": "RethinkGripper",
    "IIWA": "Robotiq140Gripper",
    "Jaco": "JacoThreeFingerGripper",
    "Kinova3": "Robotiq85Gripper",
    "UR5e": "Robotiq85Gripper",
}
GRIPPERS: tuple[str, ...] = tuple(sorted(set(OWN_GRIPPERS.values())))


def robot_index(name: str) -> int:
    """Stable integer id of a robot: its position in ROBOTS (stored as `observation.robot_index`)."""
    return ROBOTS.index(check_choice("robot", name, ROBOTS))


def check_robots(robots: list[str]) -> list[str]:
    """`robots`, each checked against ROBOTS (one line naming the first unknown one and the valid ones)."""
    return [check_choice("robot", r, ROBOTS) for r in robots]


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
