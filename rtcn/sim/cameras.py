"""Named cameras that frame the shared workspace, so the arm fills the image (stock views show it small), and
random rigs: every episode its own cameras on a shell around the workspace (`rtcn collect --camera-rig random`)."""

from dataclasses import asdict, dataclass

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


# `--camera-rig random`: an episode's K cameras, rig0 .. rig{K-1}, each drawn on a shell around the workspace's
# centre: distance, azimuth (from +x, the front camera's side; the arm stands at -x), elevation, a look-at point
# near the centre and a field of view, in these ranges. The front camera sits at 1.1 m, azimuth 0, 15 deg up.
MAX_RIG_CAMERAS = 6
RIG_CAMERAS: tuple[str, ...] = tuple(f"rig{i}" for i in range(MAX_RIG_CAMERAS))
RIG_DISTANCE_M = (0.9, 1.5)
RIG_AZIMUTH_DEG = (-110.0, 110.0)
RIG_ELEVATION_DEG = (5.0, 50.0)
RIG_LOOK_AT_JITTER_M = 0.1
RIG_FOVY_DEG = (40.0, 60.0)


def draw_rig(rng: np.random.Generator, k: int, centre: np.ndarray) -> dict[str, CameraSpec]:
    """K cameras on the shell around `centre` (world frame, m), named RIG_CAMERAS[:k]."""
    rig = {}
    for name in RIG_CAMERAS[:k]:
        distance = rng.uniform(*RIG_DISTANCE_M)
        azimuth, elevation = np.radians(rng.uniform(*RIG_AZIMUTH_DEG)), np.radians(rng.uniform(*RIG_ELEVATION_DEG))
        target = np.asarray(centre) + rng.uniform(-RIG_LOOK_AT_JITTER_M, RIG_LOOK_AT_JITTER_M, size=3)
        offset = distance * np.array(
            [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]
        )
        rig[name] = CameraSpec(
            pos=tuple(round(float(x), 4) for x in target + offset),
            target=tuple(round(float(x), 4) for x in target),
            fovy=round(float(rng.uniform(*RIG_FOVY_DEG)), 2),
        )
    return rig


def rig_record(rig: dict[str, CameraSpec]) -> dict[str, dict]:
    """The rig as an episode's record writes it (camera -> pos, target, fovy)."""
    return {name: asdict(spec) for name, spec in rig.items()}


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
    return spec_pose(CAMERAS.get(name, CAMERAS["front"]))  # a rig camera: where its episode puts it, once drawn


def spec_pose(spec: CameraSpec) -> tuple[np.ndarray, np.ndarray]:
    """(position, MuJoCo quaternion w, x, y, z) of a camera spec."""
    return np.asarray(spec.pos), look_at_quat(np.asarray(spec.pos), np.asarray(spec.target))
