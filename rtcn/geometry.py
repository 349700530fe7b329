"""Pinhole camera geometry in OpenCV's conventions: project world points to pixels, triangulate them back.

One convention everywhere a camera is written or read (collector, `rtcn validate`, the keypoint policy):

- extrinsics: the world-to-camera transform [R | t] (3, 4), camera axes x right, y down, z forward;
- intrinsics: (fx, fy, cx, cy) in pixels of the recorded image;
- pixels: continuous (u, v), u along a row to the right, v down the rows, (0, 0) the top-left corner of the
  top-left pixel, so pixel (row i, column j) spans [j, j + 1) x [i, i + 1) and its centre is (j + 0.5, i + 0.5).

MuJoCo's cameras look along their -z axis with +y up and a vertical field of view; `mujoco_camera` turns one
into the above, so calibrated real cameras and simulated ones read the same way.
"""

import numpy as np

# MuJoCo camera axes (x right, y up, z backward) -> OpenCV's (x right, y down, z forward).
_MUJOCO_TO_OPENCV = np.diag([1.0, -1.0, -1.0])


def mujoco_camera(
    pos: np.ndarray, xmat: np.ndarray, fovy_deg: float, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """(intrinsics (4,), extrinsics (3, 4)) of a MuJoCo camera at world position `pos` with orientation
    `xmat` (its axes as columns, MuJoCo's `data.cam_xmat`), rendering `width` x `height` upright images."""
    f = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2.0)  # MuJoCo's fovy is vertical; square pixels
    intrinsics = np.array([f, f, 0.5 * width, 0.5 * height])
    rotation = _MUJOCO_TO_OPENCV @ np.asarray(xmat, dtype=np.float64).reshape(3, 3).T
    extrinsics = np.concatenate([rotation, -rotation @ np.asarray(pos, dtype=np.float64)[:, None]], axis=1)
    return intrinsics, extrinsics


def project(points: np.ndarray, intrinsics: np.ndarray, extrinsics: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World points (..., 3) seen by cameras (..., 4) and (..., 3, 4) or (..., 12), broadcast together ->
    (pixels (..., 2), depth (...,) along the optical axis, metres); behind the camera depth is <= 0 and the
    pixel meaningless."""
    points = np.asarray(points, dtype=np.float64)
    ext = np.asarray(extrinsics, dtype=np.float64)
    ext = ext.reshape(*ext.shape[:-1], 3, 4) if ext.shape[-1] == 12 else ext
    cam = np.einsum("...ij,...j->...i", ext[..., :3], points) + ext[..., 3]
    fx, fy, cx, cy = np.moveaxis(np.asarray(intrinsics, dtype=np.float64), -1, 0)
    depth = cam[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        pixels = np.stack([fx * cam[..., 0] / depth + cx, fy * cam[..., 1] / depth + cy], axis=-1)
    return pixels, depth


def in_view(pixels: np.ndarray, depth: np.ndarray, width: int, height: int) -> np.ndarray:
    """Whether each projected point lands inside the image, in front of the camera (occlusion not judged)."""
    u, v = pixels[..., 0], pixels[..., 1]
    return (depth > 0) & (u >= 0) & (u < width) & (v >= 0) & (v < height)


def triangulate(
    pixels: np.ndarray, intrinsics: np.ndarray, extrinsics: np.ndarray, weights: np.ndarray | None = None
) -> np.ndarray:
    """The world point seen at `pixels` (V, 2) by V >= 2 cameras (intrinsics (V, 4), extrinsics (V, 3, 4)):
    the linear least-squares (DLT) solution, each camera's two equations scaled by `weights` (V,)."""
    pixels = np.asarray(pixels, dtype=np.float64)
    intr = np.asarray(intrinsics, dtype=np.float64)
    ext = np.asarray(extrinsics, dtype=np.float64).reshape(-1, 3, 4)
    w = np.ones(len(pixels)) if weights is None else np.asarray(weights, dtype=np.float64)
    # Normalised image coordinates x = (u - cx) / fx satisfy x * (r3 . X + t3) = r1 . X + t1, and so for y.
    x = (pixels[:, 0] - intr[:, 2]) / intr[:, 0]
    y = (pixels[:, 1] - intr[:, 3]) / intr[:, 1]
    rows = np.concatenate([x[:, None] * ext[:, 2] - ext[:, 0], y[:, None] * ext[:, 2] - ext[:, 1]])
    rows *= np.concatenate([w, w])[:, None]
    a, b = rows[:, :3], -rows[:, 3]
    return np.linalg.lstsq(a, b, rcond=None)[0]
