"""The `tcn` policy: per-frame TCN embeddings -> world-frame end-effector position, trained in lerobot-train.

Training batches carry, for every camera, the frames at `config.frame_offsets` (B, K, 3, H, W) with `<key>_is_pad`
masks (B, K); a single-frame config gets (B, 3, H, W) and no masks. Each frame is embedded on its own; the
time-contrastive loss compares embeddings and the regression head predicts the (normalised) targets of every real
moment from the embeddings of the cameras present. At inference a batch holds one frame per camera (B, 3, H, W), any
subset of the policy's cameras; the prediction is returned in metres.
"""

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor, nn

from rtcn.data.features import (
    EEF_IN_VIEW,
    EEF_PIXEL,
    EEF_POS,
    EXTRINSICS,
    IMAGE_KEY_PREFIX,
    INTRINSICS,
    JOINT_IN_VIEW,
    JOINT_PIXELS,
    N_ARM_JOINTS,
    camera_label_key,
    label_size,
)
from rtcn.errors import RtcnError

from .augment import augment_images
from .configuration_tcn import TCNConfig
from .encoders import make_encoder
from .keypoints import HeatmapHead, confidence_loss, robust_triangulate, triangulate, view_weights
from .losses import npairs_loss, triplet_loss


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
        dataset_meta = kwargs.get("dataset_meta")  # given when lerobot-train builds a policy for a dataset
        if dataset_meta is not None:
            config.check_camera_labels(dataset_meta.features)
        self.config = config
        # Stats arrive when lerobot-train builds a policy, fresh or to fine-tune; from_pretrained then restores the buffers.
        self.encoder = make_encoder(config, load_backbone_weights=dataset_stats is not None)
        target_dim = sum(config.input_features[key].shape[0] for key in config.target_keys)
        n_cams = len(config.camera_keys)
        # concat: every camera's embedding (zeros where absent) plus the presence mask.
        head_in = n_cams * (config.embedding_dim + 1) if config.fusion == "concat" else config.embedding_dim
        if config.reader == "keypoint":
            joints = N_ARM_JOINTS if config.joint_keypoints else 0
            self.heatmap = HeatmapHead(self.encoder.map_channels, confidence=config.view_confidence, joints=joints)
        else:
            self.head = nn.Sequential(
                nn.Linear(head_in, config.head_hidden_dim),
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
        # The stats LeRobot's normalizer scales the batch's targets with: those of the dataset lerobot-train hands
        # over. From scratch they are target_mean/std; fine-tuning (`--policy.path`, rtcn adapt) normalizes with
        # the new dataset's, while the loaded weights keep the stats they were trained in (`_in_model_units`).
        # Copies: loading a checkpoint writes into the buffers' tensors in place.
        self.register_buffer("batch_target_mean", mean.clone(), persistent=False)
        self.register_buffer("batch_target_std", std.clone(), persistent=False)
        # Whether the two differ, told at the first training step (the checkpoint is loaded after __init__);
        # False without stats: nothing was handed over to convert from.
        self._convert_targets: bool | None = None if dataset_stats is not None else False
        labels = torch.as_tensor(config.label_episodes or [], dtype=torch.long)
        self.register_buffer("label_episodes", labels, persistent=False)
        frames = torch.as_tensor(config.label_frames or [], dtype=torch.long)
        self.register_buffer("label_frames", frames, persistent=False)
        clicks = torch.as_tensor(config.pixel_labels or [], dtype=torch.float64).reshape(-1, 4)
        self.register_buffer("pixel_labels", clicks, persistent=False)
        self._train_forwards = 0  # counts training steps, to name the step of a non-finite loss

    def get_optim_params(self) -> list[nn.Parameter]:
        return list(self.parameters())

    def reset(self) -> None:
        """Stateless: each frame is predicted on its own."""

    def _resize(self, images: Tensor) -> Tensor:
        size = self.config.image_size
        if size == 0 or images.shape[-2:] == (size, size):
            return images
        return F.interpolate(images, size=(size, size), mode="bilinear", antialias=True, align_corners=False)

    def embed(self, images: Tensor) -> Tensor:
        """(N, 3, H, W) float images in [0, 1] -> (N, D) embeddings in the time-contrastive space."""
        features = self.encoder(self._resize(images))
        return F.normalize(features, dim=-1) if self.config.normalize_embeddings else features

    def _unnormalize(self, targets: Tensor) -> Tensor:
        return targets * self.target_std + self.target_mean

    def _in_model_units(self, targets: Tensor) -> Tensor:
        """Targets as LeRobot's normalizer scaled them -> scaled by target_mean/std, the units the head and the
        triangulation's output are in. A fine-tuning run's normalizer uses the new dataset's stats: without this
        it would train every position towards one shifted and rescaled by the two datasets' difference."""
        if self._convert_targets is None:  # once: trained from scratch on this dataset, the stats are the same
            same = torch.equal(self.batch_target_mean, self.target_mean) and torch.equal(
                self.batch_target_std, self.target_std
            )
            self._convert_targets = not same
        if not self._convert_targets:
            return targets
        return (targets * self.batch_target_std + self.batch_target_mean - self.target_mean) / self.target_std

    def _head_outputs(self, features: Tensor, present: Tensor) -> Tensor:
        """features (..., V, D), present (..., V) bool -> (..., V', T): V' = 1 (concat) or V (mean)."""
        if self.config.fusion == "concat":
            mask = present.to(features.dtype)
            fused = torch.cat([(features * mask[..., None]).flatten(-2), mask], dim=-1)
            return self.head(fused)[..., None, :]
        return self.head(features)

    def _fuse(self, outputs: Tensor, present: Tensor) -> Tensor:
        """(..., V', T) head outputs -> (..., T): the mean over the cameras present (concat: V' = 1)."""
        if self.config.fusion == "concat":
            return outputs[..., 0, :]
        weight = present.to(outputs.dtype)[..., None]
        return (outputs * weight).sum(-2) / weight.sum(-2).clamp(min=1.0)

    def _present_cameras(self, batch: dict[str, Tensor]) -> list[str]:
        keys = self.config.camera_keys
        cameras = [key for key in keys if key in batch]
        if not cameras:
            raise RtcnError(f"batch has none of the policy's cameras {keys}; keys: {', '.join(batch)}")
        return cameras

    def predict_targets(self, batch: dict[str, Tensor]) -> Tensor:
        """One frame per camera (B, 3, H, W), any subset of the cameras -> (B, target_dim), un-normalised."""
        if self.config.reader == "keypoint":
            return self.read_keypoints(batch)[0]
        keys = self.config.camera_keys
        cameras = self._present_cameras(batch)
        images = torch.stack([batch[key] for key in cameras], dim=1)  # (B, V_present, 3, H, W)
        embedded = self.encoder(self._resize(images.flatten(0, 1))).unflatten(0, images.shape[:2])
        b = images.shape[0]
        features = embedded.new_zeros(b, len(keys), embedded.shape[-1])
        present = torch.zeros(b, len(keys), dtype=torch.bool, device=embedded.device)
        for i, key in enumerate(cameras):
            features[:, keys.index(key)] = embedded[:, i]
            present[:, keys.index(key)] = True
        return self._unnormalize(self._fuse(self._head_outputs(features, present), present))

    def _labels(self, batch: dict[str, Tensor], cameras: list[str], label: str, lead: tuple[int, ...]) -> Tensor:
        """(*lead, V, n) one camera label of these cameras (`observation.cameras.<cam>.<label>`); `lead` is the
        batch's (B,) or (B, K): LeRobot hands a (1,)-shaped feature over without its last axis."""
        keys = [camera_label_key(key.removeprefix(IMAGE_KEY_PREFIX), label) for key in cameras]
        missing = [key for key in keys if key not in batch]
        if missing:
            raise RtcnError(
                f"the keypoint reader triangulates through the recorded cameras; the batch lacks {', '.join(missing)}"
            )
        n = label_size(label)
        return torch.stack([batch[key].reshape(*lead, n) for key in keys], dim=-2).to(torch.float32)

    def read_keypoints(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, Tensor]]:
        """Keypoint reader, one frame per camera (B, 3, H, W), any subset of the cameras, with their recorded
        intrinsics and extrinsics -> ((B, 3) world-frame position in metres, camera -> (B, 2) pixels)."""
        cameras = self._present_cameras(batch)
        images = torch.stack([batch[key] for key in cameras], dim=1)  # (B, V, 3, H, W)
        reading = self.heatmap(self.encoder.maps(self._resize(images.flatten(0, 1)))).unflatten(images.shape[:2])
        size = torch.tensor([images.shape[-1], images.shape[-2]], dtype=images.dtype, device=images.device)
        pixels = reading.fractions * size  # (B, V, 2)
        weights = view_weights(reading, torch.ones_like(reading.in_view))
        lead = images.shape[:1]
        intrinsics, extrinsics = (self._labels(batch, cameras, label, lead) for label in (INTRINSICS, EXTRINSICS))
        scale_px = self.config.robust_triangulation_px
        xyz = robust_triangulate(pixels, intrinsics, extrinsics, weights, self.target_mean[:3], scale_px)
        return xyz, {key.removeprefix(IMAGE_KEY_PREFIX): pixels[:, i] for i, key in enumerate(cameras)}

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        return self.select_action(batch)[:, None]

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """(B, 4): the world-frame end-effector target in metres + the held gripper command."""
        return self.to_action(self.predict_targets(batch)[:, :3])

    def to_action(self, eef: Tensor) -> Tensor:
        """(B, 3) world-frame end-effector targets (m) -> (B, 4) the action, with the held gripper command."""
        gripper = torch.full_like(eef[:, :1], self.config.held_gripper)
        return torch.cat([eef, gripper], dim=1)

    def _training_views(self, b: int, k: int, v: int, device: torch.device) -> Tensor:
        """(B, K, V) cameras the head sees: all, or for a `view_dropout` share of samples one at random."""
        present = torch.ones(b, k, v, dtype=torch.bool, device=device)
        if not self.training or self.config.fusion != "concat" or self.config.view_dropout == 0 or v == 1:
            return present
        single = torch.rand(b, device=device) < self.config.view_dropout
        one_view = F.one_hot(torch.randint(v, (b,), device=device), v).bool()
        return torch.where(single[:, None, None], one_view[:, None, :].expand(b, k, v), present)

    def _regressed(self, batch: dict[str, Tensor], real: Tensor) -> Tensor:
        """(B, K) frames the regression loss uses: real ones, of labelled episodes and frames when labels are
        sparse."""
        labelled = torch.ones_like(real[:, 0])
        if self.config.label_episodes is not None:
            labelled &= torch.isin(batch["episode_index"].reshape(-1), self.label_episodes)
        if self.config.label_frames is not None:
            labelled &= torch.isin(batch["index"].reshape(-1), self.label_frames)
        if self.config.pixel_labels is not None:  # clicked pixels replace every recorded label
            labelled = torch.zeros_like(labelled)
        return real & labelled[:, None]

    def _clicked(self, batch: dict[str, Tensor], shape: tuple[int, int, int]) -> tuple[Tensor, Tensor]:
        """(B, K, V, 2) the clicked pixels of the samples' anchor frames (0 elsewhere) and (B, K, V) where a click
        is (anchor frames only: a click labels one frame)."""
        b, k, v = shape
        index = batch["index"].reshape(-1).to(torch.float64)
        pixels = torch.zeros(b, k, v, 2, dtype=torch.float32, device=index.device)
        clicked = torch.zeros(b, k, v, dtype=torch.float32, device=index.device)
        rows, hits = (index[:, None] == self.pixel_labels[None, :, 0]).nonzero(as_tuple=True)  # sample, click
        cameras = self.pixel_labels[hits, 1].long()
        pixels[rows, 0, cameras] = self.pixel_labels[hits, 2:].to(torch.float32)
        clicked[rows, 0, cameras] = 1.0
        return pixels, clicked

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, float]]:
        cfg = self.config
        keypoint = cfg.reader == "keypoint"
        # The keypoint reader trains on the cameras the dataset films (any subset of its own); the regression
        # head's input has a slot per camera, so it needs them all.
        keys = self._present_cameras(batch) if keypoint else cfg.camera_keys
        # LeRobot drops the frame axis of videos decoded at a single delta index.
        images = [batch[key] if batch[key].dim() == 5 else batch[key][:, None] for key in keys]
        images = torch.stack(images, dim=2)  # (B, K, V, 3, H, W)
        b, k, v = images.shape[:3]
        flat = self._resize(images.flatten(0, 2))
        if self.training and cfg.augment:
            shift = 0 if keypoint else cfg.shift_pixels  # a shift would move the labelled pixel
            flat = augment_images(flat, shift, cfg.color_jitter, cfg.shuffle_channels)
        maps = self.encoder.maps(flat) if keypoint else None
        features = (self.encoder.embed_maps(maps) if keypoint else self.encoder(flat)).unflatten(0, (b, k, v))
        pad = batch.get(f"{EEF_POS}_is_pad")  # absent when the anchor is the only frame (no delta indices)
        if pad is None:
            real = torch.ones(b, k, dtype=torch.bool, device=features.device)
        else:
            real = ~(pad if pad.dim() == 2 else pad[:, None])  # (B, K): the same frame indices for every key

        present = self._training_views(b, k, v, features.device)
        targets = self._in_model_units(
            torch.cat([batch[key] if batch[key].dim() == 3 else batch[key][:, None] for key in cfg.target_keys], -1)
        )
        regressed = self._regressed(batch, real)
        keypoint_stats: dict[str, float] = {}
        if keypoint:
            size = (images.shape[-1], images.shape[-2])
            outputs, keypoint_loss, keypoint_stats = self._keypoint_outputs(batch, keys, maps, present, regressed, size)
        else:
            outputs, keypoint_loss = self._head_outputs(features, present), torch.zeros((), device=features.device)
        squared = (outputs - targets[:, :, None]).pow(2).mean(-1)  # (B, K, V')
        reg_loss = (squared * regressed[:, :, None]).sum() / (regressed.sum().clamp(min=1) * squared.shape[-1])

        if cfg.uses_tcn_loss:
            embeddings = F.normalize(features, dim=-1) if cfg.normalize_embeddings else features
            tcn_loss, accuracy = self._tcn_loss(embeddings, real)
        else:
            tcn_loss = accuracy = torch.zeros((), device=features.device)
        loss = cfg.tcn_weight * tcn_loss + cfg.regression_weight * reg_loss + cfg.keypoint_weight * keypoint_loss
        if self.training:
            self._train_forwards += 1
            if not torch.isfinite(loss):
                raise RtcnError(
                    f"non-finite training loss ({loss.item()}) at step {self._train_forwards}: stopping before a "
                    "checkpoint is written; lower --policy.optimizer_lr or check the dataset (rtcn validate)"
                )

        with torch.no_grad():
            anchor = outputs[:, 0, 0] if keypoint else self._fuse(outputs[:, 0], present[:, 0])
            error = self._unnormalize(anchor)[..., :3] - self._unnormalize(targets[:, 0])[..., :3]
            eef_err_cm = error.norm(dim=-1).mean() * 100.0
        return loss, {
            "tcn_loss": tcn_loss.item(),
            "reg_loss": reg_loss.item(),
            "eef_err_cm": eef_err_cm.item(),
            "triplet_acc": accuracy.item(),
        } | keypoint_stats

    def _keypoint_outputs(
        self,
        batch: dict[str, Tensor],
        keys: list[str],
        maps: Tensor,
        present: Tensor,
        regressed: Tensor,
        size: tuple[int, int],
    ) -> tuple[Tensor, Tensor, dict[str, float]]:
        """Training keypoint reader on the cameras `keys`: ((B, K, 1, T) triangulated positions, normalised like
        the targets; the pixel and in-view loss over the regressed frames; per-camera pixel errors of the anchors)."""
        b, k, v = present.shape
        reading = self.heatmap(maps).unflatten((b, k, v))
        fractions = reading.fractions

        def label(name: str) -> Tensor:  # (B, K, V, n)
            return self._labels(batch, keys, name, (b, k))

        scale = torch.tensor(size, dtype=fractions.dtype, device=fractions.device)
        if self.config.pixel_labels is None:
            in_view, recorded = label(EEF_IN_VIEW)[..., 0], label(EEF_PIXEL)
            weight, view_weight = in_view * regressed[..., None], regressed[..., None].expand(b, k, v)
        else:  # clicked pixels only: each is in view where it was clicked
            recorded, in_view = self._clicked(batch, (b, k, v))
            weight = view_weight = in_view
        offset = fractions - recorded / scale  # (B, K, V, 2), fractions of the image
        pixel_error = offset.abs().sum(-1)
        pixel_loss = (pixel_error * weight).sum() / weight.sum().clamp(min=1)
        bce = F.binary_cross_entropy_with_logits(reading.in_view, in_view, reduction="none")
        view_loss = (bce * view_weight).sum() / view_weight.sum().clamp(min=1)
        if reading.log_error is not None:  # the confidence head learns each view's expected pixel error
            nll = confidence_loss(reading.log_error, pixel_error)
            view_loss = view_loss + (nll * weight).sum() / weight.sum().clamp(min=1)
        weights = view_weights(reading, present)
        xyz = triangulate(fractions * scale, label(INTRINSICS), label(EXTRINSICS), weights, self.target_mean[:3])
        normalised = ((xyz - self.target_mean[:3]) / self.target_std[:3])[:, :, None]
        with torch.no_grad():
            pixels = (offset * scale).norm(dim=-1)[:, 0]  # (B, V) anchors, px
            shown = in_view[:, 0]
            stats = {
                f"pixel_err_{key.removeprefix(IMAGE_KEY_PREFIX)}": (
                    (pixels[:, i] * shown[:, i]).sum() / shown[:, i].sum().clamp(min=1)
                ).item()
                for i, key in enumerate(keys)
            }
        loss = pixel_loss + view_loss
        if self.config.trains_joint_keypoints:
            joint_loss, stats["joint_pixel_err"] = self._joint_loss(reading.joints, label, regressed, scale)
            loss = loss + self.config.joint_keypoint_weight * joint_loss
        return normalised, loss, stats

    @staticmethod
    def _joint_loss(
        joints: Tensor, label: Callable[[str], Tensor], regressed: Tensor, scale: Tensor
    ) -> tuple[Tensor, float]:
        """The joint heatmaps' pixel loss (L1, fractions of the image) over the recorded joints in view of the
        regressed frames, and their mean pixel error of the anchors (px)."""
        recorded = label(JOINT_PIXELS).unflatten(-1, (N_ARM_JOINTS, 2)) / scale  # (B, K, V, J, 2)
        shown = label(JOINT_IN_VIEW) * regressed[..., None, None]  # (B, K, V, J)
        offset = joints - recorded
        loss = (offset.abs().sum(-1) * shown).sum() / shown.sum().clamp(min=1)
        with torch.no_grad():
            anchors = shown[:, 0]
            error = ((offset[:, 0] * scale).norm(dim=-1) * anchors).sum() / anchors.sum().clamp(min=1)
        return loss, error.item()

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
