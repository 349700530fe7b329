"""Training-time image augmentation on batched tensors (cheap enough to run inside `forward`)."""

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor


def random_shift(images: Tensor, max_shift: int) -> Tensor:
    """Translate each image by up to `max_shift` whole pixels, replicating the border (DrQ-style)."""
    if max_shift == 0:
        return images
    n, _, h, w = images.shape
    padded = F.pad(images, (max_shift,) * 4, mode="replicate")
    ph, pw = h + 2 * max_shift, w + 2 * max_shift
    identity = torch.eye(2, 3, device=images.device, dtype=images.dtype).expand(n, 2, 3)
    # The identity grid over the output size, rescaled, samples the centre crop of the padded image.
    grid = F.affine_grid(identity, [n, 3, h, w], align_corners=False)
    grid = grid * torch.tensor([w / pw, h / ph], device=images.device, dtype=images.dtype)
    pixels = torch.randint(-max_shift, max_shift + 1, (n, 1, 1, 2), device=images.device).to(images.dtype)
    grid = grid + pixels * torch.tensor([2 / pw, 2 / ph], device=images.device, dtype=images.dtype)
    return F.grid_sample(padded, grid, mode="nearest", align_corners=False)


def color_jitter(images: Tensor, strength: float) -> Tensor:
    """Scale brightness and contrast of each image by factors in [1 - strength, 1 + strength]."""
    if strength == 0:
        return images
    n = images.shape[0]
    brightness, contrast = 1 + strength * (2 * torch.rand(2, n, 1, 1, 1, device=images.device, dtype=images.dtype) - 1)
    mean = images.mean(dim=(1, 2, 3), keepdim=True)
    return ((images - mean) * contrast + mean * brightness).clamp(0.0, 1.0)


def channel_shuffle(images: Tensor) -> Tensor:
    """Permute the colour channels of each image at random: the views of one instant no longer share colours."""
    order = torch.rand(images.shape[0], 3, device=images.device).argsort(dim=1)
    return images.gather(1, order[:, :, None, None].expand_as(images))


def augment_images(images: Tensor, max_shift: int, jitter: float, shuffle_channels: bool = False) -> Tensor:
    """(N, 3, H, W) in [0, 1] -> same shape, each image augmented independently."""
    images = color_jitter(random_shift(images, max_shift), jitter)
    return channel_shuffle(images) if shuffle_channels else images
