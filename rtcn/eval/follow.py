"""Drive a target arm along an end-effector path with one simulator per robot, reused across paths.

Building a robosuite scene costs seconds while following a 10-frame path costs a fraction of one, so the
eval keeps one `ArmSim` per target robot and resets it between paths. The reset is deterministic (no
initialisation noise, no randomisation), so following a path here gives the same achieved path as the
`rtcn_imitation` env stepping the same targets.
"""

from dataclasses import dataclass

import numpy as np

from rtcn.sim.env import ArmSim


@dataclass
class Followed:
    achieved: np.ndarray  # (T, 3) world-frame end-effector positions after each step, metres
    images: dict[str, np.ndarray]  # camera -> (T, H, W, 3) uint8, the arm after each step


def follow_path(sim: ArmSim, targets: np.ndarray, gripper: np.ndarray) -> Followed:
    """Reset `sim`, then command each absolute world-frame target (T, 3) with its gripper value (T,)."""
    sim.reset()
    frames = [sim.step(p, float(g)) for p, g in zip(np.asarray(targets), np.asarray(gripper), strict=True)]
    return Followed(
        achieved=np.stack([f.eef_pos for f in frames]).astype(np.float64),
        images={cam: np.stack([f.images[cam] for f in frames]) for cam in sim.cameras},
    )


class ArmPool:
    """Lazily built `ArmSim`s, per robot one rendering `cameras` and one not rendering (5x faster)."""

    def __init__(self, cameras: list[str], image_size: int):
        self.cameras, self.image_size = list(cameras), image_size
        self._sims: dict[tuple[str, bool], ArmSim] = {}

    def follow(self, robot: str, targets: np.ndarray, gripper: np.ndarray, render: bool = True) -> Followed:
        """Follow the path on `robot`; `images` is empty unless `render`."""
        key = (robot, render)
        if key not in self._sims:
            self._sims[key] = ArmSim(robot, self.cameras if render else [], self.image_size)
        return follow_path(self._sims[key], targets, gripper)

    def close(self) -> None:
        for sim in self._sims.values():
            sim.close()
        self._sims.clear()

    def __enter__(self) -> "ArmPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
