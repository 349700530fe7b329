"""Controller-lag compensation: each arm's OSC trails its command by a fraction of a frame or so, so B is
commanded where the path will be `lead` frames later.

Most of the gap between robot B's achieved path and the path it is told to follow is this lag, not
reach or accuracy (docs/RESULTS.md, "Controller lag"). Offline, the whole path is known before B moves,
so B follows it sampled at t + lead (`lead_path`); live (the `rtcn_imitation` env), only the frames so
far are known, so a causal filter's velocity leads the command (rtcn.sim.live_filter).
"""

import numpy as np

from rtcn.errors import RtcnError, check_choice
from rtcn.robots import ROBOTS, SPEC_ARMS

# Each arm's effective delay in frames at LEAD_FPS: its achieved end-effector path is, best fit, its commanded
# path delayed by this much (absolute world-frame OSC_POSE at kp 1500). Measured by
#     python benchmarks/controller_lag.py --paths 3 --frames 400 --fps 20
# (docs/RESULTS.md, "Controller lag"); rerun it when an arm, the controller or its gains change.
CONTROLLER_LEAD_FRAMES: dict[str, float] = {
    "Panda": 0.59,
    "Sawyer": 0.62,
    "IIWA": 0.59,
    "Jaco": 0.60,
    "Kinova3": 0.61,
    "UR5e": 0.58,
    # python benchmarks/controller_lag.py --paths 3 --frames 400 --fps 20 --robots Arx5 VX300S
    "Arx5": 0.63,
    "VX300S": 0.63,
}
LEAD_FPS = 20  # the control rate the leads were measured at


def controller_lead(robot: str, fps: int) -> float:
    """The measured lead of `robot` in frames at `fps`; an RtcnError for an unknown robot, or an arm or a rate
    not measured (an arm added to ROBOTS has no lead until the benchmark is rerun; an arm spec's is its
    `lead_frames`)."""
    check_choice("robot", robot, ROBOTS)
    measured = CONTROLLER_LEAD_FRAMES.get(robot, SPEC_ARMS[robot].lead_frames if robot in SPEC_ARMS else None)
    if measured is None:
        raise RtcnError(
            f"no controller lead measured for robot {robot!r}; measured: {', '.join(CONTROLLER_LEAD_FRAMES)} "
            "(run benchmarks/controller_lag.py, an arm spec's with --arm-spec, and give it as the spec's "
            "lead_frames; or pass --lead 0 to replay without compensation)"
        )
    if fps != LEAD_FPS:
        # The lag depends on how long each command is held (1 / fps): a lead measured at one rate is not
        # the lead at another.
        raise RtcnError(
            f"controller leads were measured at {LEAD_FPS} fps, not {fps} fps; pass --lead FRAMES explicitly "
            "(0: no compensation)"
        )
    return measured


def resolve_lead(robot: str, fps: int, lead: float | None) -> float:
    """The lead to replay with: `lead` frames as given (0: off), or `robot`'s measured lead when None."""
    if lead is None:
        return controller_lead(robot, fps)
    check_lead(lead)
    return float(lead)


def check_lead(lead: float) -> float:
    """`lead` if it is a finite number of frames >= 0 (a negative lead would delay the arm further)."""
    if not np.isfinite(lead) or lead < 0:
        raise RtcnError(f"lead must be a finite number of frames >= 0 (0: no compensation), got {lead}")
    return lead


def lead_path(path: np.ndarray, lead: float) -> np.ndarray:
    """`path` (T, D) sampled at t + `lead` frames, linearly interpolated between frames (the lead is
    fractional), the last point held once t + lead passes the end. Lead 0 returns the path's values exactly."""
    path = np.asarray(path, dtype=np.float64)
    check_lead(lead)
    frames = np.arange(len(path), dtype=np.float64)
    at = np.minimum(frames + lead, frames[-1])
    return np.stack([np.interp(at, frames, path[:, k]) for k in range(path.shape[1])], axis=1)
