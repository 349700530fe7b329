"""Configuration of the `tcn` policy: Time-Contrastive Network encoder + end-effector regression head."""

from collections.abc import Iterable
from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.configs.types import FeatureType
from lerobot.optim import AdamWConfig
from lerobot.optim.schedulers import CosineAnnealingWithWarmupSchedulerConfig

from rtcn.configs.train import TCN_LOSSES
from rtcn.data.features import (
    CAMERA_LABEL_NAMES,
    EEF_POS,
    IMAGE_KEY_PREFIX,
    JOINT_LABEL_NAMES,
    STATE,
    camera_label_key,
)
from rtcn.errors import RtcnError, check_choice, check_positive

# encdec: an encoder-decoder trunk (rtcn.policies.tcn.encoders.EncoderDecoderEncoder) for the keypoint reader.
BACKBONES: tuple[str, ...] = ("conv_softargmax", "resnet18", "encdec")
MAP_BACKBONES: tuple[str, ...] = ("conv_softargmax", "encdec")  # the ones with maps a heatmap reads
CONV_NORMS: tuple[str, ...] = ("batch", "group", "none")
FUSIONS: tuple[str, ...] = ("concat", "mean")
SCHEDULERS: tuple[str, ...] = ("cosine", "constant")
MULTI_VIEW_LOSSES: tuple[str, ...] = ("mv_triplet", "npairs")
# How the end-effector position is read: a head regressing xyz from the embeddings, or a heatmap per camera at
# the gripper's pixel, triangulated through the recorded cameras (needs the datasets' camera labels).
READERS: tuple[str, ...] = ("regression", "keypoint")


@PreTrainedConfig.register_subclass("tcn")
@dataclass
class TCNConfig(PreTrainedConfig):
    """Time-Contrastive Network (Sermanet et al. 2018) trained jointly with an end-effector regressor.

    Every camera frame is embedded on its own by the encoder phi. The regression head reads the world-frame
    end-effector position (and optionally the joint state) from the embeddings of all cameras at once
    (`fusion="concat"`), with a mask telling which cameras are present; training drops views at random
    (`view_dropout`) so one camera alone still yields a prediction, as imitation from a single video needs.
    The time-contrastive loss shapes the embedding:

    - `triplet`: single-view triplets. Anchor at t, positives at t +- 1..pos_window, negatives at
      t +- k * neg_window (k = 1..n_negative_offsets), all from the same camera and episode.
    - `mv_triplet`: anchor and positive at the same instant from two cameras, negatives from the
      anchor's camera at t +- k * neg_window.
    - `npairs`: same-instant pairs across cameras; the other pairs of the batch are the negatives. It
      needs only frame t, so every sample of a batch is an independent moment.

    The frames come through `observation_delta_indices`, so the stock LeRobot loop loads them; frames
    that LeRobot clamped at an episode edge (`*_is_pad`) never serve as a positive or negative.
    Total loss = tcn_weight * L_tcn + regression_weight * L_regression. The default `tcn_weight=0` is
    regression alone (one frame per sample), the study's winner; `regression_weight=0` is pure TCN.
    The defaults are the winners of the learning study (docs/learning.md).
    """

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            # Images stay in [0, 1]; the encoder centres them itself.
            "VISUAL": NormalizationMode.IDENTITY,
            # Regression targets (eef position, joint state) are standardised with dataset stats.
            "STATE": NormalizationMode.MEAN_STD,
            # select_action already returns metres: the action is never regressed in normalised space.
            "ACTION": NormalizationMode.IDENTITY,
        }
    )

    # Encoder phi.
    backbone: str = "conv_softargmax"
    embedding_dim: int = 32
    # conv_softargmax (encdec: c, 2c, 4c down, 2c up): widths c, c, 2c, 2c of its four conv layers, and the
    # normalisation after each
    # (batch norm trains several times faster than none at equal steps; "group" for batch-size-1 training).
    conv_channels: int = 32
    conv_norm: str = "batch"
    # Keypoints per camera: the maps of the last conv layer, each read out as one (x, y) by the soft-argmax
    # (0: 2 * conv_channels). A few force the head to locate a few salient parts (the gripper) rather than
    # the layout of every link, which is what an arm it never saw would change.
    conv_keypoints: int = 0
    # Dilation of the 3x3 conv layers after the first: a wider receptive field at the same cost and resolution.
    conv_dilation: int = 1
    # Square side the frames are resized to before the encoder (0: as recorded). Lets one dataset serve
    # several encoder resolutions; 64 px costs a quarter of 128 px per step.
    image_size: int = 64
    # Local torchvision ResNet-18 state dict (resnet18 only); the Hub is unreachable, so no download.
    # Read only when a fresh policy is built for training: a checkpoint carries its own weights.
    pretrained_backbone_path: str | None = None
    normalize_embeddings: bool = True  # L2-normalise embeddings (the original TCN); False is the seed's

    # Training-time image augmentation (off in eval mode).
    augment: bool = True
    # Random translation up to this many pixels (replicate padding). Kept small: with fixed cameras a shift
    # moves the arm in the image as much as a real motion would, i.e. it is label noise for the regressor.
    shift_pixels: int = 2
    color_jitter: float = 0.2  # brightness and contrast factors drawn from [1 - j, 1 + j]
    # Random colour-channel order per image. Colours are randomized per frame but shared by the cameras of
    # one instant, so a multi-view loss can match views by colour alone; shuffling breaks that shortcut.
    shuffle_channels: bool = False

    # The reader: "regression" (the head below reads xyz from the embeddings) or "keypoint" (per camera, a
    # heatmap over the conv maps, its soft-argmax supervised at the recorded eef pixel; xyz by confidence-weighted
    # triangulation through the recorded cameras, so nothing about 3D is learned). The keypoint reader's loss
    # is keypoint_weight * (pixel error as a fraction of the image + in-view BCE) + regression_weight * the
    # triangulated position's squared error; with one camera in view the point on its ray nearest the training
    # mean is returned. Shifts are not applied to its images (they would move the labelled pixel).
    reader: str = "regression"
    keypoint_weight: float = 1.0
    # The keypoint reader's per-view confidence: a head that predicts each view's expected pixel error (trained
    # by its likelihood, rtcn.policies.tcn.keypoints.confidence_loss), so a view that cannot see the gripper well
    # weighs less in the triangulation; off: every in-view camera weighs the same.
    view_confidence: bool = False
    # Heatmaps of every arm joint's pixel as well (the recorded joint_pixels, docs/policy.md), trained by their
    # pixel loss times joint_keypoint_weight: the trunk learns to see the whole arm, not only the gripper. Only the
    # gripper is triangulated and imitated; the joint heatmaps are a training signal (0: their head, no loss).
    joint_keypoints: bool = False
    joint_keypoint_weight: float = 1.0
    # Where > 0, the reader's triangulation at inference reweights each view by its reprojection residual (a
    # Cauchy weight of this scale, pixels of the recorded frame; keypoints.robust_triangulate): with three or
    # more cameras, a view that disagrees with the others stops pulling the point. 0: the weighted solve alone.
    robust_triangulation_px: float = 0.0

    # Regression head.
    fusion: str = "concat"  # "concat": one head over every camera's embedding; "mean": per-camera, averaged
    view_dropout: float = 0.25  # concat only: fraction of training samples that see one random camera only
    head_hidden_dim: int = 128
    regress_state: bool = False  # also regress `observation.state` (joints + gripper), as in the paper
    regression_weight: float = 1.0
    # Semi-supervised training: regress only frames of these episode indices (None: all), while the
    # time-contrastive loss still sees every episode.
    label_episodes: list[int] | None = None
    # Few-label training (`rtcn adapt --frames`): regress only samples whose frame is one of these dataset
    # frame indices (LeRobot's `index`; None: all).
    label_frames: list[int] | None = None
    # Clicked labels (`rtcn adapt --pixel-labels`): rows (dataset frame index, camera position in the policy's
    # cameras, u, v); when set, the keypoint reader's pixel loss reads only these, in place of the recorded
    # pixels, and no recorded label (3D or pixel) trains.
    pixel_labels: list[list[float]] | None = None
    held_gripper: float = -1.0  # gripper command select_action returns (-1 open, 1 closed)

    # Time-contrastive loss. Off by default: in the learning study (docs/learning.md) no TCN variant beat
    # regression alone at the same budget; the seed trained with tcn_weight 0.4.
    tcn_loss: str = "triplet"
    tcn_weight: float = 0.0
    margin: float = 0.2  # on squared distances (the original TCN: 0.2 with normalised embeddings)
    pos_window: int = 2
    neg_window: int = 6
    n_negative_offsets: int = 1
    npairs_temperature: float = 0.1

    # Training preset: AdamW, linear warm-up then cosine annealing to 0 over lerobot-train's --steps.
    optimizer_lr: float = 3e-3  # sized for the small conv net; lower it for resnet18
    optimizer_weight_decay: float = 1e-4
    scheduler: str = "cosine"
    scheduler_warmup_steps: int = 100

    def __post_init__(self) -> None:
        super().__post_init__()
        check_choice("backbone", self.backbone, BACKBONES)
        check_choice("tcn_loss", self.tcn_loss, TCN_LOSSES)
        check_choice("conv_norm", self.conv_norm, CONV_NORMS)
        check_choice("fusion", self.fusion, FUSIONS)
        check_choice("scheduler", self.scheduler, SCHEDULERS)
        check_choice("reader", self.reader, READERS)
        check_positive("policy.conv_dilation", self.conv_dilation)
        if self.reader == "keypoint" and (self.backbone not in MAP_BACKBONES or self.regress_state):
            raise RtcnError(
                f"policy.reader=keypoint reads the maps of a {' or '.join(MAP_BACKBONES)} backbone and regresses the "
                f"end-effector only; got backbone={self.backbone!r}, regress_state={self.regress_state}"
            )
        if self.keypoint_weight < 0:
            raise RtcnError(f"policy.keypoint_weight must be >= 0, got {self.keypoint_weight}")
        for name in ("view_confidence", "joint_keypoints", "robust_triangulation_px"):
            if getattr(self, name) and self.reader != "keypoint":
                raise RtcnError(f"policy.{name} is the keypoint reader's; got reader={self.reader!r}")
        if self.joint_keypoint_weight < 0:
            raise RtcnError(f"policy.joint_keypoint_weight must be >= 0, got {self.joint_keypoint_weight}")
        if self.robust_triangulation_px < 0:
            raise RtcnError(f"policy.robust_triangulation_px must be >= 0, got {self.robust_triangulation_px}")
        if self.image_size != 0 and self.image_size < 16:
            raise RtcnError(f"policy.image_size must be 0 (as recorded) or >= 16 pixels, got {self.image_size}")
        if not 0 <= self.view_dropout < 1:
            raise RtcnError(f"policy.view_dropout must be in [0, 1), got {self.view_dropout}")
        if self.scheduler_warmup_steps < 0:
            raise RtcnError(f"policy.scheduler_warmup_steps must be >= 0, got {self.scheduler_warmup_steps}")
        for name in ("embedding_dim", "conv_channels", "head_hidden_dim", "pos_window", "neg_window"):
            check_positive(f"policy.{name}", getattr(self, name))
        check_positive("policy.n_negative_offsets", self.n_negative_offsets)
        if self.conv_keypoints < 0:
            raise RtcnError(f"policy.conv_keypoints must be 0 (2 * conv_channels) or >= 1, got {self.conv_keypoints}")
        check_positive("policy.npairs_temperature", self.npairs_temperature)
        if self.pos_window >= self.neg_window:
            raise RtcnError(
                f"policy.pos_window ({self.pos_window}) must be smaller than policy.neg_window "
                f"({self.neg_window}): a frame cannot be both a positive and a negative"
            )
        if self.tcn_weight < 0 or self.regression_weight < 0:
            raise RtcnError(
                f"loss weights must be >= 0, got tcn_weight={self.tcn_weight}, "
                f"regression_weight={self.regression_weight}"
            )
        if self.tcn_weight == 0 and self.regression_weight == 0:
            raise RtcnError("tcn_weight and regression_weight are both 0: nothing to train")
        if self.shift_pixels < 0 or not 0 <= self.color_jitter < 1:
            raise RtcnError(
                f"need shift_pixels >= 0 and 0 <= color_jitter < 1, got {self.shift_pixels} and {self.color_jitter}"
            )

    @property
    def uses_tcn_loss(self) -> bool:
        return self.tcn_weight > 0

    @property
    def positive_offsets(self) -> list[int]:
        """Frame offsets of the same-view positives (single-view triplet only)."""
        if not self.uses_tcn_loss or self.tcn_loss != "triplet":
            return []
        return [sign * k for k in range(1, self.pos_window + 1) for sign in (-1, 1)]

    @property
    def negative_offsets(self) -> list[int]:
        """Frame offsets of the same-episode negatives (triplet losses; n-pairs uses the batch)."""
        if not self.uses_tcn_loss or self.tcn_loss == "npairs":
            return []
        return [sign * k * self.neg_window for k in range(1, self.n_negative_offsets + 1) for sign in (-1, 1)]

    @property
    def frame_offsets(self) -> list[int]:
        """Anchor first, then positives, then negatives: the order `TCNPolicy.forward` relies on."""
        return [0, *self.positive_offsets, *self.negative_offsets]

    @property
    def observation_delta_indices(self) -> list[int] | None:
        """`frame_offsets` for LeRobot's loader; None for the anchor alone, so that LeRobot reads each sample's
        own row and frames without its per-key delta queries (half the loading time of a sample)."""
        offsets = self.frame_offsets
        return offsets if len(offsets) > 1 else None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    @property
    def camera_keys(self) -> list[str]:
        return list(self.image_features)

    @property
    def trains_joint_keypoints(self) -> bool:
        """Whether the recorded joint pixels train: joint heatmaps, a weight, and no clicked labels in their place."""
        return self.joint_keypoints and self.joint_keypoint_weight > 0 and self.pixel_labels is None

    @property
    def camera_label_keys(self) -> list[str]:
        """The camera label features the keypoint reader reads, camera by camera (none for regression)."""
        return self.label_keys_of(self.camera_keys)

    def label_keys_of(self, image_keys: list[str]) -> list[str]:
        """The camera label features the keypoint reader reads for these of its cameras (none for regression)."""
        if self.reader != "keypoint":
            return []
        labels = [*CAMERA_LABEL_NAMES, *(JOINT_LABEL_NAMES if self.trains_joint_keypoints else [])]
        return [camera_label_key(key.removeprefix(IMAGE_KEY_PREFIX), label) for key in image_keys for label in labels]

    @property
    def target_keys(self) -> list[str]:
        """Regression targets, concatenated in this order (eef position first)."""
        return [EEF_POS, STATE] if self.regress_state else [EEF_POS]

    def get_optimizer_preset(self) -> AdamWConfig:
        return AdamWConfig(lr=self.optimizer_lr, weight_decay=self.optimizer_weight_decay)

    def get_scheduler_preset(self) -> CosineAnnealingWithWarmupSchedulerConfig | None:
        if self.scheduler == "constant":
            return None
        return CosineAnnealingWithWarmupSchedulerConfig(num_warmup_steps=self.scheduler_warmup_steps)

    def check_camera_labels(self, dataset_features: Iterable[str]) -> None:
        """The keypoint reader's camera labels are in the dataset it is about to train on (they are not policy
        input features: a saved config does not list them), for each of its cameras the dataset films: the
        reader trains on any subset of them."""
        features = set(dataset_features)
        filmed = [key for key in self.camera_keys if key in features]
        missing = [key for key in self.label_keys_of(filmed) if key not in features]
        if missing:
            raise RtcnError(
                f"policy.reader=keypoint needs the camera labels; the dataset lacks {', '.join(missing)} "
                "(datasets collected before rtcn recorded them: collect anew, or use policy.reader=regression"
                f"{'; policy.joint_keypoint_weight=0 trains without the joint labels' if self.joint_keypoints else ''})"
            )

    def validate_features(self) -> None:
        """Check the dataset gives what the losses need, and keep only the features the policy reads."""
        features = self.input_features or {}
        if not self.image_features:
            raise RtcnError(f"the tcn policy needs a camera; dataset features: {', '.join(features)}")
        for key in self.target_keys:
            if key not in features:
                raise RtcnError(f"the dataset has no {key!r} (the regression target); features: {', '.join(features)}")
        if self.uses_tcn_loss and self.tcn_loss in MULTI_VIEW_LOSSES and len(self.image_features) < 2:
            raise RtcnError(
                f"tcn_loss {self.tcn_loss!r} needs two or more cameras, the dataset has "
                f"{', '.join(self.image_features)}; use tcn_loss 'triplet' for one camera"
            )
        # Only the cameras and the regression targets go through the normaliser (robot_index is an id); the
        # camera labels reach the keypoint reader as recorded, in pixels and metres (`check_camera_labels`).
        self.input_features = {
            key: ft for key, ft in features.items() if ft.type is FeatureType.VISUAL or key in self.target_keys
        }
