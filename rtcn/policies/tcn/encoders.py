"""Image encoders phi: (N, 3, H, W) float images in [0, 1] -> (N, D) embeddings."""

from pathlib import Path

import torch
import torch.nn.functional as F  # noqa: N812
import torchvision
from torch import Tensor, nn

from rtcn.errors import RtcnError

from .configuration_tcn import TCNConfig


class SpatialSoftArgmax(nn.Module):
    """(N, C, H, W) feature maps -> (N, 2C) expected (x, y) under each channel's softmax: a keypoint each.

    The TCN paper's head: coordinates of salient features (the arm's links) rather than their appearance,
    which is what a position regressor needs. Works for any image size (the grid is built per call).
    """

    def __init__(self) -> None:
        super().__init__()
        self.log_temperature = nn.Parameter(torch.zeros(1))

    def forward(self, features: Tensor) -> Tensor:
        n, c, h, w = features.shape
        ys = torch.linspace(-1.0, 1.0, h, device=features.device, dtype=features.dtype)
        xs = torch.linspace(-1.0, 1.0, w, device=features.device, dtype=features.dtype)
        grid_y, grid_x = torch.meshgrid(ys, xs, indexing="ij")
        grid = torch.stack([grid_x.flatten(), grid_y.flatten()], dim=1)  # (H*W, 2)
        logits = features.flatten(2)  # (N, C, H*W)
        # Standardise each map over space first: freshly initialised convs give near-flat maps whose
        # softmax is uniform, so every image would start at the same keypoints and learn nothing.
        logits = (logits - logits.mean(-1, keepdim=True)) / (logits.std(-1, keepdim=True) + 1e-6)
        attention = torch.softmax(logits / self.log_temperature.exp(), dim=-1)
        return (attention @ grid).flatten(1)


def _norm(kind: str, channels: int) -> nn.Module:
    if kind == "batch":
        return nn.BatchNorm2d(channels)
    if kind == "group":
        return nn.GroupNorm(min(8, channels), channels)
    return nn.Identity()


class ConvSoftArgmaxEncoder(nn.Module):
    """Small conv net + spatial soft-argmax + linear: the CPU default (about 0.1M parameters).

    Widths c, c, 2c, `keypoints` (0: 2c), the first layer at stride 2 and the others dilated by `dilation`; each
    conv but the last is followed by `norm` and a ReLU. The last layer's maps go straight to the soft-argmax, one
    keypoint per channel.
    """

    def __init__(
        self, channels: int, embedding_dim: int, norm: str = "batch", keypoints: int = 0, dilation: int = 1
    ) -> None:
        super().__init__()
        widths = [channels, channels, 2 * channels, keypoints or 2 * channels]
        self.map_channels = widths[-1]
        layers: list[nn.Module] = []
        c_in = 3
        for i, c_out in enumerate(widths):
            first, last = i == 0, i == len(widths) - 1
            if first:
                layers.append(nn.Conv2d(c_in, c_out, kernel_size=5, stride=2, padding=2))
            else:
                layers.append(nn.Conv2d(c_in, c_out, kernel_size=3, padding=dilation, dilation=dilation))
            if not last:
                layers += [_norm(norm, c_out), nn.ReLU()]
            c_in = c_out
        self.convs = nn.Sequential(*layers)
        self.keypoints = SpatialSoftArgmax()
        self.project = nn.Linear(2 * widths[-1], embedding_dim)

    def maps(self, images: Tensor) -> Tensor:
        """(N, 3, H, W) -> (N, C, H / 2, W / 2): the last conv layer's maps."""
        return self.convs(images - 0.5)

    def embed_maps(self, maps: Tensor) -> Tensor:
        return self.project(self.keypoints(maps))

    def forward(self, images: Tensor) -> Tensor:
        return self.embed_maps(self.maps(images))


class EncoderDecoderEncoder(nn.Module):
    """A wide-field encoder-decoder trunk for the keypoint reader (`backbone=encdec`, about 0.55M parameters at
    32 channels): down to 1/8 of the image (widths c, 2c, 4c), two dilated convs there (dilation 2 and 4: a field
    that spans the whole arm), then back up to 1/2 with skips from the 1/4 and 1/2 maps, so the heatmap is as
    fine as conv_softargmax's while each cell sees the arm around the gripper, not only the gripper.
    Embeddings: a spatial soft-argmax over its last maps, as conv_softargmax's."""

    def __init__(self, channels: int, embedding_dim: int, norm: str = "batch") -> None:
        super().__init__()
        c = channels

        def block(c_in: int, c_out: int, stride: int = 1, dilation: int = 1, kernel: int = 3) -> nn.Sequential:
            pad = dilation * (kernel // 2)
            conv = nn.Conv2d(c_in, c_out, kernel, stride=stride, padding=pad, dilation=dilation)
            return nn.Sequential(conv, _norm(norm, c_out), nn.ReLU())

        self.down1 = block(3, c, stride=2, kernel=5)  # 1/2
        self.down2 = block(c, 2 * c, stride=2)  # 1/4
        self.down3 = block(2 * c, 4 * c, stride=2)  # 1/8
        self.middle = nn.Sequential(block(4 * c, 4 * c, dilation=2), block(4 * c, 4 * c, dilation=4))
        self.up2 = block(4 * c + 2 * c, 2 * c)  # 1/4, with the 1/4 skip
        self.up1 = nn.Conv2d(2 * c + c, 2 * c, 3, padding=1)  # 1/2, with the 1/2 skip: the maps
        self.map_channels = 2 * c
        self.keypoints = SpatialSoftArgmax()
        self.project = nn.Linear(2 * self.map_channels, embedding_dim)

    def maps(self, images: Tensor) -> Tensor:
        """(N, 3, H, W) -> (N, 2c, H / 2, W / 2)."""
        half = self.down1(images - 0.5)
        quarter = self.down2(half)
        deep = self.middle(self.down3(quarter))
        up = F.interpolate(deep, size=quarter.shape[-2:], mode="bilinear", align_corners=False)
        up = self.up2(torch.cat([up, quarter], dim=1))
        up = F.interpolate(up, size=half.shape[-2:], mode="bilinear", align_corners=False)
        return self.up1(torch.cat([up, half], dim=1))

    def embed_maps(self, maps: Tensor) -> Tensor:
        return self.project(self.keypoints(maps))

    def forward(self, images: Tensor) -> Tensor:
        return self.embed_maps(self.maps(images))


class ResNet18Encoder(nn.Module):
    """torchvision ResNet-18 with its classifier replaced by a linear embedding layer."""

    # ImageNet statistics: what a pretrained ResNet expects; harmless for random init.
    MEAN = (0.485, 0.456, 0.406)
    STD = (0.229, 0.224, 0.225)

    def __init__(self, embedding_dim: int, weights_path: str | None = None) -> None:
        super().__init__()
        self.net = torchvision.models.resnet18(weights=None)
        if weights_path is not None:
            path = Path(weights_path)
            if not path.is_file():
                raise RtcnError(f"policy.pretrained_backbone_path {weights_path!r} is not a file")
            self.net.load_state_dict(torch.load(path, map_location="cpu", weights_only=True))
        self.net.fc = nn.Linear(self.net.fc.in_features, embedding_dim)
        self.register_buffer("mean", torch.tensor(self.MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(self.STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, images: Tensor) -> Tensor:
        return self.net((images - self.mean) / self.std)


def make_encoder(config: TCNConfig, load_backbone_weights: bool) -> nn.Module:
    """The encoder `config.backbone` names; local ResNet weights only when asked (fresh training)."""
    if config.backbone == "resnet18":
        weights = config.pretrained_backbone_path if load_backbone_weights else None
        return ResNet18Encoder(config.embedding_dim, weights)
    if config.backbone == "encdec":
        return EncoderDecoderEncoder(config.conv_channels, config.embedding_dim, config.conv_norm)
    return ConvSoftArgmaxEncoder(
        config.conv_channels, config.embedding_dim, config.conv_norm, config.conv_keypoints, config.conv_dilation
    )
