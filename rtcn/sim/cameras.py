"""Named cameras that frame the shared workspace, so the arm fills the image (stock views show it small)."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CameraSpec:
    """A camera placed at `pos` looking at `target` (world frame, metres) with vertical field of view `fovy`."""

    pos: tuple[float, float, float]
    target: tuple[float, float, float]
    fovy: float = 50.0


# Robot bases sit near x = -0.56 at table height; the workspace box is in front of them (rtcn.robots.WORKSPACE).
CAMERAS: dict[str, CameraSpec] = {
    "front": CameraSpec(pos=(0.75, 0.0, 1.30), target=(-0.30, 0.0, 1.17)),
    "side": CameraSpec(pos=(-0.25, 1.10, 1.30), target=(-0.25, 0.0, 1.17)),
    "diagonal": CameraSpec(pos=(0.45, 0.80, 1.45), target=(-0.30, 0.0, 1.12)),
}


def look_at_quat(pos: np.ndarray, target: np.ndarray) -> np.ndarray:
    """MuJoCo camera orientation (w, x, y, z): the camera looks along its -z axis with +y up."""
    from scipy.spatial.transform import Rotation  # a second to import: not for `rtcn collect --help`

    forward = np.asarray(target, dtype=np.float64) - np.asarray(pos, dtype=np.float64)
    forward /= np.linalg.norm(forward)
    up_world = np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
    right = np.cross(forward, up_world)
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    x, y, z, w = Rotation.from_matrix(np.stack([right, up, -forward], axis=1)).as_quat()
    return np.array([w, x, y, z])


def camera_pose(name: str) -> tuple[np.ndarray, np.ndarray]:
    spec = CAMERAS[name]
    return np.asarray(spec.pos), look_at_quat(np.asarray(spec.pos), np.asarray(spec.target))
