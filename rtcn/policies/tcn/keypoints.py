"""The keypoint reader's parts: a heatmap per camera image at the gripper, and triangulation through the
recorded cameras (rtcn.geometry's conventions, in torch so the position's error trains the heatmaps)."""

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

# Pull of the triangulation toward the prior point (the training mean), relative to a camera's equations (of
# order 1): negligible with two cameras in view, and with one it picks the point on its ray nearest the prior.
PRIOR_WEIGHT = 1e-4


class HeatmapHead(nn.Module):
    """(N, C, h, w) conv maps -> the gripper's expected position as fractions of the image's width and height
    (N, 2), by a soft-argmax over one heatmap (integral regression), and an in-view logit (N,)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.score = nn.Sequential(
            nn.ReLU(), nn.Conv2d(channels, channels, 3, padding=1), nn.ReLU(), nn.Conv2d(channels, 1, 1)
        )
        self.log_temperature = nn.Parameter(torch.zeros(1))
        self.in_view = nn.Linear(channels, 1)

    def forward(self, maps: Tensor) -> tuple[Tensor, Tensor]:
        n, _, h, w = maps.shape
        logits = self.score(maps).flatten(1) / self.log_temperature.exp()  # (N, h*w)
        attention = torch.softmax(logits, dim=-1).view(n, h, w)
        # Cell centres as fractions of the image: cell j of w spans [j / w, (j + 1) / w).
        xs = (torch.arange(w, device=maps.device, dtype=maps.dtype) + 0.5) / w
        ys = (torch.arange(h, device=maps.device, dtype=maps.dtype) + 0.5) / h
        fractions = torch.stack([(attention.sum(1) * xs).sum(-1), (attention.sum(2) * ys).sum(-1)], dim=-1)
        return fractions, self.in_view(F.adaptive_max_pool2d(F.relu(maps), 1).flatten(1))[:, 0]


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
