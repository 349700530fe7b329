"""The keypoint reader's parts: a heatmap per camera image at the gripper, and triangulation through the
recorded cameras (rtcn.geometry's conventions, in torch so the position's error trains the heatmaps)."""

import math
from typing import NamedTuple

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

# Pull of the triangulation toward the prior point (the training mean), relative to a camera's equations (of
# order 1): negligible with two cameras in view, and with one it picks the point on its ray nearest the prior.
PRIOR_WEIGHT = 1e-4
# Reweighting rounds of the robust triangulation (robust_triangulate): a residual's weight settles in a few.
ROBUST_STEPS = 5
# The confidence head's starting expected pixel error (L1 over u and v, a fraction of the image): 4 px of 64.
INITIAL_LOG_ERROR = math.log(1 / 16)


class ViewReading(NamedTuple):
    """What the heatmap head reads from one camera image: the gripper's position as fractions of the image's
    width and height (N, 2), an in-view logit (N,), with a confidence head the log of its expected pixel error
    (N,; fractions of the image, L1 over u and v) that weights the view in the triangulation (else None), and with
    joint heatmaps each arm joint slot's position (N, J, 2; fractions, else None)."""

    fractions: Tensor
    in_view: Tensor
    log_error: Tensor | None
    joints: Tensor | None = None

    def unflatten(self, shape: tuple[int, ...]) -> "ViewReading":
        """The reading with its first axis (N) split into `shape` (e.g. batch x views)."""
        return ViewReading(*(None if t is None else t.unflatten(0, shape) for t in self))


class HeatmapHead(nn.Module):
    """(N, C, h, w) conv maps -> the gripper's expected position by a soft-argmax over one heatmap (integral
    regression), an in-view logit and, with `confidence`, the log of the expected pixel error, from the pooled
    maps and the heatmap's spread (Learnable Triangulation's per-view confidence, Iskakov et al. 2019). With
    `joints`, as many more heatmaps, one per arm joint slot (DREAM's keypoints along the arm's chain)."""

    def __init__(self, channels: int, confidence: bool = False, joints: int = 0) -> None:
        super().__init__()
        self.score = nn.Sequential(
            nn.ReLU(), nn.Conv2d(channels, channels, 3, padding=1), nn.ReLU(), nn.Conv2d(channels, 1 + joints, 1)
        )
        self.log_temperature = nn.Parameter(torch.zeros(1))
        self.in_view = nn.Linear(channels, 1)
        self.log_error = nn.Linear(channels + 1, 1) if confidence else None
        if self.log_error is not None:  # every view starts at the same expected error
            nn.init.zeros_(self.log_error.weight)
            nn.init.constant_(self.log_error.bias, INITIAL_LOG_ERROR)

    def forward(self, maps: Tensor) -> ViewReading:
        n, _, h, w = maps.shape
        logits = self.score(maps).flatten(2) / self.log_temperature.exp()  # (N, P, h*w): gripper, then joints
        attention = torch.softmax(logits, dim=-1).view(n, -1, h, w)
        # Cell centres as fractions of the image: cell j of w spans [j / w, (j + 1) / w).
        xs = (torch.arange(w, device=maps.device, dtype=maps.dtype) + 0.5) / w
        ys = (torch.arange(h, device=maps.device, dtype=maps.dtype) + 0.5) / h
        px, py = attention.sum(2), attention.sum(3)  # (N, P, w), (N, P, h) marginals
        points = torch.stack([(px * xs).sum(-1), (py * ys).sum(-1)], dim=-1)  # (N, P, 2)
        fractions, joints = points[:, 0], (points[:, 1:] if points.shape[1] > 1 else None)
        pooled = F.adaptive_max_pool2d(F.relu(maps), 1).flatten(1)
        in_view = self.in_view(pooled)[:, 0]
        if self.log_error is None:
            return ViewReading(fractions, in_view, None, joints)
        px, py = px[:, 0], py[:, 0]
        spread = (px * xs**2).sum(-1) - fractions[:, 0] ** 2 + (py * ys**2).sum(-1) - fractions[:, 1] ** 2
        spread = spread.clamp(min=1e-8).sqrt()  # the heatmap's own standard deviation, fractions of the image
        log_error = self.log_error(torch.cat([pooled, spread[:, None]], dim=-1))[:, 0]
        return ViewReading(fractions, in_view, log_error, joints)


def view_weights(reading: ViewReading, present: Tensor) -> Tensor:
    """(..., V) triangulation weights: each present view's in-view probability, times, with a confidence head,
    its share of the views' inverse squared expected errors (scaled by V, so weights stay of order 1 against
    PRIOR_WEIGHT); `reading`'s fields shaped (..., V)."""
    weights = torch.sigmoid(reading.in_view) * present
    if reading.log_error is None:
        return weights
    precision = torch.softmax((-2 * reading.log_error).masked_fill(~present.bool(), float("-inf")), dim=-1)
    return weights * precision.nan_to_num(0.0) * present.shape[-1]


def confidence_loss(log_error: Tensor, pixel_error: Tensor) -> Tensor:
    """Per-view negative log-likelihood of the observed pixel error under a Laplace of scale exp(`log_error`):
    minimal where the scale is the expected error. The error is detached: the heatmap is trained by its own
    pixel loss, the confidence head only learns how far off it is."""
    return pixel_error.detach() * torch.exp(-log_error) + log_error


def triangulate(pixels: Tensor, intrinsics: Tensor, extrinsics: Tensor, weights: Tensor, prior: Tensor) -> Tensor:
    """(..., V, 2) pixels seen by V cameras ((..., V, 4) intrinsics, (..., V, 12) world-to-camera extrinsics),
    weighted (..., V) -> (..., 3) world point: the weighted linear least-squares (DLT) solution, with a small pull
    toward `prior` (3,) so that one camera, or none, still gives a point (`PRIOR_WEIGHT`)."""
    ext = extrinsics.unflatten(-1, (3, 4))
    x = (pixels[..., 0] - intrinsics[..., 2]) / intrinsics[..., 0]
    y = (pixels[..., 1] - intrinsics[..., 3]) / intrinsics[..., 1]
    # Each camera: x * (r3 . X + t3) = r1 . X + t1, and so for y: rows (a . X = b).
    rows = torch.cat(
        [x[..., None] * ext[..., 2, :] - ext[..., 0, :], y[..., None] * ext[..., 2, :] - ext[..., 1, :]], -2
    )
    w = torch.cat([weights, weights], dim=-1)[..., None]
    a, b = rows[..., :3], -rows[..., 3:]
    eye = torch.eye(3, device=a.device, dtype=a.dtype)
    normal = (a * w).transpose(-1, -2) @ a + PRIOR_WEIGHT * eye
    rhs = (a * w).transpose(-1, -2) @ b + PRIOR_WEIGHT * prior[:, None]
    return torch.linalg.solve(normal, rhs)[..., 0]


def reproject(points: Tensor, intrinsics: Tensor, extrinsics: Tensor) -> Tensor:
    """(..., 3) world points into V cameras ((..., V, 4) intrinsics, (..., V, 12) extrinsics) -> (..., V, 2)
    pixels (rtcn.geometry.project's pinhole, in torch)."""
    ext = extrinsics.unflatten(-1, (3, 4))
    cam = (ext[..., :3] @ points[..., None, :, None])[..., 0] + ext[..., 3]  # (..., V, 3)
    z = cam[..., 2].clamp(min=1e-6)
    return torch.stack(
        [
            intrinsics[..., 0] * cam[..., 0] / z + intrinsics[..., 2],
            intrinsics[..., 1] * cam[..., 1] / z + intrinsics[..., 3],
        ],
        dim=-1,
    )


def robust_triangulate(
    pixels: Tensor, intrinsics: Tensor, extrinsics: Tensor, weights: Tensor, prior: Tensor, scale_px: float
) -> Tensor:
    """`triangulate` robust to one view that disagrees with the rest (the arm's own links read as the gripper):
    from the most self-consistent leave-one-view-out point (the one whose remaining views, two or more weighing
    at least half, reproject it closest), ROBUST_STEPS rounds of iteratively reweighted least squares, each
    view's weight times a Cauchy weight 1 / (1 + (r / scale_px)^2) of its reprojection residual r (pixels).
    Fewer than three views, or `scale_px` 0: `triangulate` alone (two views that disagree cannot tell which one
    is off)."""

    def residuals(xyz: Tensor) -> Tensor:  # (..., V) reprojection errors, pixels
        return (reproject(xyz, intrinsics, extrinsics) - pixels).norm(dim=-1)

    xyz = triangulate(pixels, intrinsics, extrinsics, weights, prior)
    views = pixels.shape[-2]
    if views < 3 or scale_px <= 0:
        return xyz
    starts, spreads = [], []
    for view in range(views):
        keep = weights.clone()
        keep[..., view] = 0
        start = triangulate(pixels, intrinsics, extrinsics, keep, prior)
        spread = (residuals(start) * keep).sum(-1) / keep.sum(-1).clamp(min=1e-6)
        starts.append(start)
        spreads.append(spread.masked_fill((keep >= 0.5).sum(-1) < 2, float("inf")))
    spread, best = torch.stack(spreads, -1).min(-1)
    chosen = torch.stack(starts, -2).gather(-2, best[..., None, None].expand(*best.shape, 1, 3))[..., 0, :]
    xyz = torch.where(torch.isfinite(spread)[..., None], chosen, xyz)
    for _ in range(ROBUST_STEPS):
        xyz = triangulate(pixels, intrinsics, extrinsics, weights / (1 + (residuals(xyz) / scale_px) ** 2), prior)
    return xyz
