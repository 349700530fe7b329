"""The `tcn` policy: per-frame TCN embedding -> world-frame end-effector position, trained in lerobot-train.

Training batches carry, for every camera, the frames at `config.observation_delta_indices`
(B, K, 3, H, W) with `<key>_is_pad` masks (B, K). Each frame is embedded on its own; the time-contrastive
loss compares embeddings and the regression head predicts the (normalised) targets of every real frame.
At inference a batch holds one frame per camera (B, 3, H, W); predictions of the cameras present are
averaged and returned in metres.
"""

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor, nn

from rtcn.data.features import EEF_POS
from rtcn.errors import RtcnError

from .augment import augment_images
from .configuration_tcn import TCNConfig
from .encoders import make_encoder
from .losses import npairs_loss, triplet_loss

NORM_EPS = 1e-8  # NormalizerProcessorStep's epsilon, so un-normalising here inverts the preprocessor


class TCNPolicy(PreTrainedPolicy):
    """Time-Contrastive Network with an end-effector regression head (see `TCNConfig`)."""

    config_class = TCNConfig
    name = "tcn"

    def __init__(
        self,
        config: TCNConfig,
        dataset_stats: Mapping[str, Mapping[str, Any]] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(config)
        config.validate_features()
        self.config = config
        # Stats arrive only when lerobot-train builds a fresh policy; from_pretrained restores the buffers.
        self.encoder = make_encoder(config, load_backbone_weights=dataset_stats is not None)
        target_dim = sum(config.input_features[key].shape[0] for key in config.target_keys)
        self.head = nn.Sequential(
            nn.Linear(config.embedding_dim, config.head_hidden_dim),
            nn.ReLU(),
            nn.Linear(config.head_hidden_dim, target_dim),
        )
        mean, std = torch.zeros(target_dim), torch.ones(target_dim)
        if dataset_stats is not None:
            mean = _concat_stat(dataset_stats, config.target_keys, "mean")
            std = _concat_stat(dataset_stats, config.target_keys, "std")
        # Target statistics, to report and return positions in metres.
        self.register_buffer("target_mean", mean)
        self.register_buffer("target_std", std)

    def get_optim_params(self) -> list[nn.Parameter]:
        return list(self.parameters())

    def reset(self) -> None:
        """Stateless: each frame is predicted on its own."""

    def embed(self, images: Tensor) -> Tensor:
        """(N, 3, H, W) float images in [0, 1] -> (N, D) embeddings in the time-contrastive space."""
        features = self.encoder(images)
        return F.normalize(features, dim=-1) if self.config.normalize_embeddings else features

    def _unnormalize(self, targets: Tensor) -> Tensor:
        return targets * self.target_std + self.target_mean

    def predict_targets(self, batch: dict[str, Tensor]) -> Tensor:
        """One frame per camera (B, 3, H, W) -> (B, target_dim) un-normalised targets, camera-averaged."""
        cameras = [key for key in self.config.camera_keys if key in batch]
        if not cameras:
            raise RtcnError(
                f"batch has none of the policy's cameras {self.config.camera_keys}; keys: {', '.join(batch)}"
            )
        images = torch.stack([batch[key] for key in cameras], dim=1)  # (B, V, 3, H, W)
        predictions = self.head(self.encoder(images.flatten(0, 1))).unflatten(0, images.shape[:2])
        return self._unnormalize(predictions.mean(dim=1))

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        return self.select_action(batch)[:, None]

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """(B, 4): the world-frame end-effector target in metres + the held gripper command."""
        eef = self.predict_targets(batch)[:, :3]
        gripper = torch.full_like(eef[:, :1], self.config.held_gripper)
        return torch.cat([eef, gripper], dim=1)

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, float]]:
        cfg = self.config
        # LeRobot drops the frame axis of videos decoded at a single delta index (n-pairs loads only t).
        images = [batch[key] if batch[key].dim() == 5 else batch[key][:, None] for key in cfg.camera_keys]
        images = torch.stack(images, dim=2)  # (B, K, V, 3, H, W)
        b, k, v = images.shape[:3]
        flat = images.flatten(0, 2)
        if self.training and cfg.augment:
            flat = augment_images(flat, cfg.shift_pixels, cfg.color_jitter)
        features = self.encoder(flat).unflatten(0, (b, k, v))  # (B, K, V, D)
        real = ~batch[f"{EEF_POS}_is_pad"]  # (B, K): the same frame indices for every key

        predictions = self.head(features)  # (B, K, V, target_dim)
        targets = torch.cat([batch[key] for key in cfg.target_keys], dim=-1)[:, :, None]  # (B, K, 1, T)
        squared = (predictions - targets).pow(2).mean(-1)  # (B, K, V)
        reg_loss = (squared * real[:, :, None]).sum() / (real.sum() * v)

        embeddings = F.normalize(features, dim=-1) if cfg.normalize_embeddings else features
        tcn_loss, accuracy = self._tcn_loss(embeddings, real)
        loss = cfg.tcn_weight * tcn_loss + cfg.regression_weight * reg_loss

        with torch.no_grad():
            error = self._unnormalize(predictions[:, 0])[..., :3] - self._unnormalize(targets[:, 0])[..., :3]
            eef_err_cm = error.norm(dim=-1).mean() * 100.0
        return loss, {
            "tcn_loss": tcn_loss.item(),
            "reg_loss": reg_loss.item(),
            "eef_err_cm": eef_err_cm.item(),
            "triplet_acc": accuracy.item(),
        }

    def _tcn_loss(self, z: Tensor, real: Tensor) -> tuple[Tensor, Tensor]:
        """z (B, K, V, D) ordered [anchor, positives, negatives] along K; real (B, K) marks unclamped ones."""
        cfg = self.config
        n_pos = len(cfg.positive_offsets)
        pos, neg = slice(1, 1 + n_pos), slice(1 + n_pos, None)
        v = z.shape[2]
        if cfg.tcn_loss == "triplet":
            views = [(view, view) for view in range(v)]
        else:  # multi-view: every ordered pair of distinct cameras
            views = [(a, p) for a in range(v) for p in range(v) if a != p]
        losses, accuracies = [], []
        for a, p in views:
            if cfg.tcn_loss == "npairs":
                loss, acc = npairs_loss(z[:, 0, a], z[:, 0, p], cfg.npairs_temperature)
            elif cfg.tcn_loss == "mv_triplet":
                always = torch.ones_like(real[:, :1])
                loss, acc = triplet_loss(z[:, 0, a], z[:, :1, p], z[:, neg, a], always, real[:, neg], cfg.margin)
            else:
                loss, acc = triplet_loss(z[:, 0, a], z[:, pos, a], z[:, neg, a], real[:, pos], real[:, neg], cfg.margin)
            losses.append(loss)
            accuracies.append(acc)
        return torch.stack(losses).mean(), torch.stack(accuracies).mean()


def _concat_stat(stats: Mapping[str, Mapping[str, Any]], keys: list[str], name: str) -> Tensor:
    return torch.cat([torch.as_tensor(np.asarray(stats[key][name]), dtype=torch.float32) for key in keys])
