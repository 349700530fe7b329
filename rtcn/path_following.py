"""Whether an arm followed its commanded path: the collector's acceptance test of an episode and one of `rtcn
validate`'s checks, the same three figures and bounds for both.

An arm that cannot follow (a rescaled arm out of reach, a simulation gone unstable) is recorded tangled or far
from where its action says it is: its frames teach a reader the wrong pose, and a replay of it has no floor.
The bounds sit well clear of what the six arms as robosuite builds them do on every path (docs/RESULTS.md,
"Followed paths"; benchmarks/path_following.py measures them).
"""

from dataclasses import dataclass
from typing import Any

import numpy as np

from rtcn.robots import WORKSPACE

# The bounds, against benchmarks/path_following.py's 40 episodes per arm (seed 7, 60 frames at 20 fps): the six
# arms as robosuite builds them stay within 2.7 cm of their targets (Jaco once 5.6), move at most 3.1 cm a frame
# and stay within 2.7 cm of the box stretched to their home; the rescaled arms that lose their path miss it by
# 10 to 100 cm.
# The first second carries the arm from its home pose into the box: its distance to the target is not checked.
SETTLE_S = 1.0
MAX_TRACKING_M = 0.08  # commanded vs achieved end-effector, after SETTLE_S
MAX_SPEED_M_S = 1.0  # the end-effector's largest move in one frame is this over the fps
# How far the end-effector may go outside the workspace box stretched to hold its first position (the path runs
# from the arm's home, which a rescaled arm may have outside the box, into the box); the box's floor minus it
# is the table top.
BOX_MARGIN_M = 0.10
CHECKS = ("tracking", "jump", "workspace")


@dataclass(frozen=True)
class PathFault:
    """The first frame at which an episode broke a bound: which check, the figure and the bound (m)."""

    check: str  # one of CHECKS
    frame: int
    value_m: float
    bound_m: float

    def describe(self) -> str:
        """One clause: the figure, where, and the bound."""
        value, bound = 100 * self.value_m, 100 * self.bound_m
        if self.check == "tracking":
            what = f"{value:.1f} cm from its commanded position"
            rule = f"bound {bound:g} cm after the first {SETTLE_S:g} s"
        elif self.check == "jump":
            what, rule = f"a jump of {value:.1f} cm in one frame", f"bound {bound:.2g} cm"
        else:
            what, rule = (
                f"{value:.1f} cm outside the workspace box",
                f"bound {bound:g} cm, the box stretched to its home",
            )
        return f"{what} at frame {self.frame} ({rule})"

    def record(self) -> dict[str, Any]:
        """What meta/rtcn_collection.json keeps of a rejected draw."""
        return {"check": self.check, "frame": self.frame, "value_cm": round(100 * self.value_m, 2)}


def path_figures(achieved: np.ndarray, targets: np.ndarray, fps: int) -> dict[str, np.ndarray]:
    """Per frame (m), for each of CHECKS: the distance to the commanded position (0 before SETTLE_S), the move
    since the previous frame (0 at the first), the distance outside the workspace box stretched to hold the
    first position."""
    achieved = np.asarray(achieved, dtype=np.float64).reshape(-1, 3)
    targets = np.asarray(targets, dtype=np.float64).reshape(-1, 3)
    tracking = np.linalg.norm(achieved - targets, axis=1)
    tracking[: round(SETTLE_S * fps)] = 0.0
    jump = np.concatenate([[0.0], np.linalg.norm(np.diff(achieved, axis=0), axis=1)])
    low, high = np.minimum(WORKSPACE.low, achieved[0]), np.maximum(WORKSPACE.high, achieved[0])
    outside = np.linalg.norm(np.maximum(np.maximum(low - achieved, achieved - high), 0.0), axis=1)
    return {"tracking": tracking, "jump": jump, "workspace": outside}


def bounds(fps: int) -> dict[str, float]:
    """Each check's bound (m) at `fps` frames per second."""
    return {"tracking": MAX_TRACKING_M, "jump": MAX_SPEED_M_S / fps, "workspace": BOX_MARGIN_M}


def path_fault(achieved: np.ndarray, targets: np.ndarray, fps: int) -> PathFault | None:
    """The earliest frame at which the achieved path (T, 3) breaks a bound against its targets (T, 3), or None
    when the arm followed. Both are read as float32 first, as the dataset stores them, so the collector and
    `rtcn validate` decide the same on the same episode."""
    achieved = np.asarray(achieved, dtype=np.float32)
    targets = np.asarray(targets, dtype=np.float32)
    limits = bounds(fps)
    faults = []
    for check, figure in path_figures(achieved, targets, fps).items():
        over = np.flatnonzero(figure > limits[check])
        if len(over):
            faults.append(PathFault(check, int(over[0]), float(figure[over[0]]), limits[check]))
    return min(faults, key=lambda f: (f.frame, CHECKS.index(f.check)), default=None)
