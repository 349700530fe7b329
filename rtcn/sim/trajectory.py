"""Smooth, varied random end-effector paths: random waypoints joined by minimum-jerk segments.

The seed paper's random actions oscillated and covered little; min-jerk segments between uniformly drawn
waypoints, at varied speeds with occasional pauses, give smooth paths that fill the workspace box.
"""

from dataclasses import dataclass

import numpy as np

from rtcn.robots import Workspace


@dataclass(frozen=True)
class MotionConfig:
    """How the random path is drawn (speeds in m/s, durations in s)."""

    speed_range: tuple[float, float] = (0.08, 0.30)
    pause_prob: float = 0.25
    pause_range: tuple[float, float] = (0.2, 0.8)
    gripper_toggle_prob: float = 0.35
    min_segment_s: float = 0.5


def min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk time scaling on s in [0, 1]: zero velocity and acceleration at both ends."""
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def random_path(
    start: np.ndarray,
    n_frames: int,
    fps: int,
    workspace: Workspace,
    rng: np.random.Generator,
    motion: MotionConfig = MotionConfig(),
) -> tuple[np.ndarray, np.ndarray]:
    """Return (targets (n_frames, 3) world-frame metres, gripper (n_frames,) in {-1, 1}) starting at `start`."""
    low, high = np.asarray(workspace.low), np.asarray(workspace.high)
    targets = np.empty((n_frames, 3))
    gripper = np.empty(n_frames)
    grip = -1.0
    t = 0
    # The first frames move from the home pose into the box smoothly as well.
    current = np.asarray(start, dtype=np.float64)
    while t < n_frames:
        goal = rng.uniform(low, high)
        speed = rng.uniform(*motion.speed_range)
        duration = max(motion.min_segment_s, np.linalg.norm(goal - current) / speed)
        steps = max(1, round(duration * fps))
        s = min_jerk(np.arange(1, steps + 1) / steps)
        seg = current + s[:, None] * (goal - current)
        n = min(steps, n_frames - t)
        targets[t : t + n] = seg[:n]
        gripper[t : t + n] = grip
        t += n
        current = goal
        if rng.random() < motion.gripper_toggle_prob:
            grip = -grip
        if t < n_frames and rng.random() < motion.pause_prob:
            n = min(max(1, round(rng.uniform(*motion.pause_range) * fps)), n_frames - t)
            targets[t : t + n] = current
            gripper[t : t + n] = grip
            t += n
    return targets, gripper
