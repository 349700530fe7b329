"""Load a trained `tcn` checkpoint and run it on whole episodes of numpy frames (the eval's entry point)."""

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.policies.factory import make_pre_post_processors
from lerobot.processor import NormalizerProcessorStep, PolicyProcessorPipeline

from rtcn.data.features import (
    CAMERA_KEY_PREFIX,
    EEF_IN_VIEW,
    EEF_PIXEL,
    STATE,
    camera_from_key,
    camera_label_key,
    image_key,
)
from rtcn.errors import DamagedFileError, RtcnError, read_json

from .modeling_tcn import TCNPolicy

CONFIG_FILE = "config.json"
MODEL_FILE = "model.safetensors"
# The processor pipelines LeRobot saves next to the weights; each names its steps' state files.
PROCESSOR_FILES = ("policy_preprocessor.json", "policy_postprocessor.json")


@dataclass
class EpisodeReading:
    """What a policy reads from one episode's frames."""

    eef: np.ndarray  # (T, 3) world-frame end-effector positions (m)
    pixels: dict[str, np.ndarray]  # keypoint reader: camera -> (T, 2) the gripper's pixel it reads; else empty


def pixel_errors(pixels: dict[str, np.ndarray], camera_labels: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Camera -> the distances (pixels of the recorded image) between the pixel a keypoint reader read
    (`EpisodeReading.pixels`) and the recorded eef pixel, on the frames where that pixel is in the image."""
    errors = {}
    for cam, read in pixels.items():
        shown = camera_labels[camera_label_key(cam, EEF_IN_VIEW)][:, 0] > 0.5
        errors[cam] = np.linalg.norm(read - camera_labels[camera_label_key(cam, EEF_PIXEL)], axis=1)[shown]
    return errors


@dataclass
class TCNRunner:
    """A loaded policy with its processors; runs frames through them in batches of `batch_size`."""

    policy: TCNPolicy
    preprocessor: PolicyProcessorPipeline
    postprocessor: PolicyProcessorPipeline
    batch_size: int = 64
    # The caller's camera -> the policy's camera it is read as (`read_cameras`); a name not in it is its own.
    camera_map: dict[str, str] = field(default_factory=dict)

    @property
    def cameras(self) -> list[str]:
        """Camera names the policy was trained on (e.g. ["front", "side"])."""
        return [camera_from_key(key) for key in self.policy.config.camera_keys]

    def read_cameras(self, available: list[str]) -> list[str]:
        """Which of `available` (a dataset's cameras) the policy reads, and under which of its names.

        The policy's own cameras where the dataset has any of them. Otherwise a keypoint reader, whose heatmap
        head reads every view alike and triangulates through each frame's recorded camera, reads the dataset's
        cameras in their order as its own (a policy trained on random rigs, rig0 rig1 ..., reading named
        cameras, or the reverse); a regressor's head is fixed to its cameras' slots, so it reads none.
        """
        own = [cam for cam in self.cameras if cam in available]
        if own or not self.reads_keypoints:
            self.camera_map = {}
            return own
        shared = available[: len(self.cameras)]
        self.camera_map = dict(zip(shared, self.cameras, strict=False))
        return shared

    def _policy_camera(self, camera: str) -> str:
        return self.camera_map.get(camera, camera)

    def _policy_label_key(self, key: str) -> str:
        """`observation.cameras.<camera>.<label>` under the policy's name for that camera."""
        camera, label = key.removeprefix(CAMERA_KEY_PREFIX).split(".", 1)
        return camera_label_key(self._policy_camera(camera), label)

    @property
    def device(self) -> torch.device:
        return next(self.policy.parameters()).device

    @property
    def training_stats(self) -> dict[str, dict[str, Any]]:
        """Per-feature stats of the dataset the policy trained on: LeRobot's meta/stats.json of that dataset,
        which lerobot-train gave the normalizer and the checkpoint saved with it."""
        (normalizer,) = [step for step in self.preprocessor.steps if isinstance(step, NormalizerProcessorStep)]
        return normalizer.stats

    @property
    def training_mean_eef(self) -> np.ndarray:
        """(3,) mean end-effector position (m) of the dataset the policy trained on: the `target_mean` it
        unnormalises its output with (the end-effector position comes first among its targets)."""
        return self.policy.target_mean[:3].cpu().numpy().astype(np.float64)

    def _check_frames(self, frames: np.ndarray, camera: str) -> None:
        policy_camera = self._policy_camera(camera)
        if policy_camera not in self.cameras:
            raise RtcnError(f"unknown camera {camera!r}; the policy reads: {', '.join(self.cameras)}")
        if self.policy.config.image_size:  # the policy resizes: any square frame will do
            side = frames.shape[1] if frames.ndim == 4 else 0
            expected, shape_ok = "(T, S, S, 3) with S >= 16", frames.ndim == 4 and frames.shape[1:] == (side, side, 3)
            shape_ok = shape_ok and side >= 16
        else:
            _, height, width = self.policy.config.image_features[image_key(policy_camera)].shape
            expected, shape_ok = (
                f"(T, {height}, {width}, 3) (the training size)",
                frames.shape[1:] == (height, width, 3),
            )
        if frames.dtype != np.uint8 or frames.ndim != 4 or not shape_ok:
            raise RtcnError(f"camera {camera!r}: expected {expected} uint8 frames, got {frames.shape} {frames.dtype}")

    @staticmethod
    def _to_tensor(frames: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.ascontiguousarray(frames)).permute(0, 3, 1, 2).float() / 255.0

    @property
    def reads_keypoints(self) -> bool:
        """Whether the policy triangulates heatmaps through the recorded cameras (it then needs them)."""
        return self.policy.config.reader == "keypoint"

    def _batches(
        self, images: dict[str, np.ndarray], state: np.ndarray | None, camera_labels: dict[str, np.ndarray] | None
    ) -> Iterator[dict[str, Any]]:
        """The preprocessed batches of one episode's frames (every check of `predict_eef` first)."""
        if not images:
            raise RtcnError(f"no images given; the policy reads: {', '.join(self.cameras)}")
        lengths = set()
        for camera, frames in images.items():
            self._check_frames(frames, camera)
            lengths.add(len(frames))
        if state is not None:
            lengths.add(len(state))
        if len(lengths) != 1:
            raise RtcnError(f"images and state must have equal frame counts, got lengths {sorted(lengths)}")
        n_frames = lengths.pop()
        self.policy.eval()
        for start in range(0, n_frames, self.batch_size):
            chunk = slice(start, start + self.batch_size)
            batch: dict[str, Any] = {
                image_key(self._policy_camera(cam)): self._to_tensor(f[chunk]) for cam, f in images.items()
            }
            if state is not None:
                batch[STATE] = torch.as_tensor(np.asarray(state[chunk]), dtype=torch.float32)
            for key, values in (camera_labels or {}).items():
                batch[self._policy_label_key(key)] = torch.as_tensor(np.asarray(values[chunk]), dtype=torch.float32)
            yield self.preprocessor(batch)

    @torch.no_grad()
    def read_episode(
        self,
        images: dict[str, np.ndarray],
        state: np.ndarray | None = None,
        camera_labels: dict[str, np.ndarray] | None = None,
    ) -> EpisodeReading:
        """`predict_eef`'s positions and, for the keypoint reader, the pixels it read on the way, from one pass of
        the encoder per frame (the eval and `rtcn best-checkpoint` report both)."""
        eef: list[np.ndarray] = []
        pixels: dict[str, list[np.ndarray]] = {}
        caller_camera = {policy_cam: cam for cam, policy_cam in self.camera_map.items()}
        for batch in self._batches(images, state, camera_labels):
            if self.reads_keypoints:
                xyz, read = self.policy.read_keypoints(batch)
                action = self.policy.to_action(xyz)  # what select_action returns: it reads the same keypoints
                for cam, px in read.items():
                    pixels.setdefault(caller_camera.get(cam, cam), []).append(px.cpu().numpy())
            else:
                action = self.policy.select_action(batch)
            eef.append(self.postprocessor(action)[:, :3].cpu().numpy())
        return EpisodeReading(
            eef=np.concatenate(eef).astype(np.float64),
            pixels={cam: np.concatenate(parts).astype(np.float64) for cam, parts in pixels.items()},
        )

    def predict_eef(
        self,
        images: dict[str, np.ndarray],
        state: np.ndarray | None = None,
        camera_labels: dict[str, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Per-camera (T, H, W, 3) uint8 frames of one episode -> (T, 3) world-frame eef positions (m).

        Any non-empty subset of the policy's cameras works (the head fuses the ones given). `state` (T, 8) is passed
        along as `observation.state` for policies that read it; the default tcn policy reads images only.
        `camera_labels` (`observation.cameras.<cam>.<label>` -> (T, n), as `Episode.camera_labels` holds them) give
        the keypoint reader the recorded cameras it triangulates through.
        """
        return self.read_episode(images, state, camera_labels).eef

    def predict_pixels(
        self, images: dict[str, np.ndarray], camera_labels: dict[str, np.ndarray]
    ) -> dict[str, np.ndarray]:
        """Keypoint reader only: camera -> (T, 2) the gripper's pixel it reads in that camera's frames."""
        if not self.reads_keypoints:
            raise RtcnError("predict_pixels needs a policy with policy.reader=keypoint")
        return self.read_episode(images, camera_labels=camera_labels).pixels

    @torch.no_grad()
    def embed(self, frames: np.ndarray, camera: str) -> np.ndarray:
        """(T, H, W, 3) uint8 frames from `camera` -> (T, D) embeddings (L2-normalised if configured so)."""
        self._check_frames(frames, camera)
        self.policy.eval()
        out = []
        for start in range(0, len(frames), self.batch_size):
            images = self._to_tensor(frames[start : start + self.batch_size]).to(self.device)
            out.append(self.policy.embed(images).cpu().numpy())
        return np.concatenate(out)


def checkpoint_fix(folder: Path) -> str:
    """What to run for a damaged checkpoint folder: the same words wherever one of its files is bad."""
    return (
        f"the checkpoint {folder} is damaged: export it again from its training run (`rtcn export-policy`) "
        "or download it again"
    )


def _check_safetensors(path: Path, fix: str) -> None:
    """The header of a safetensors file parses and its tensors fill the file exactly (what a cut or
    overwritten file fails); reads the header only."""
    from safetensors import SafetensorError, safe_open

    if not path.is_file():
        raise DamagedFileError(path, "is missing", fix)
    try:
        with safe_open(str(path), framework="pt"):
            pass
    except SafetensorError as err:
        raise DamagedFileError(path, f"is not a safetensors file (truncated or corrupt: {err})", fix) from err


def check_checkpoint_files(path: Path) -> None:
    """Every file `load_tcn` reads is there and well formed (JSON that parses, safetensors whose header
    parses and whose size fits it), else one DamagedFileError naming the first bad one; LeRobot itself raises
    FileNotFoundError, SafetensorError or a Hub lookup of the folder's name from deep inside its loaders."""
    fix = checkpoint_fix(path)
    state_files = [MODEL_FILE]
    for name in PROCESSOR_FILES:
        pipeline = read_json(path / name, fix)
        steps = pipeline.get("steps") if isinstance(pipeline, dict) else None
        if not isinstance(steps, list):
            raise DamagedFileError(path / name, "is not a LeRobot processor pipeline (no list of steps)", fix)
        state_files += [step["state_file"] for step in steps if isinstance(step, dict) and "state_file" in step]
    for name in state_files:
        _check_safetensors(path / name, fix)


def load_tcn(checkpoint: str | Path, device: str = "cpu") -> TCNRunner:
    """Load the tcn policy saved in the folder `checkpoint` (it holds config.json) onto `device`.

    Run folders, step folders and Hub repo ids go through `rtcn.runs.checkpoint.load_checkpoint`.
    """
    path = Path(checkpoint)
    if not (path / CONFIG_FILE).is_file():
        raise RtcnError(
            f"no {CONFIG_FILE} in {path}: pass a pretrained_model folder, or resolve a run folder or Hub "
            "repo id with rtcn.runs.checkpoint.load_checkpoint"
        )
    config_json = read_json(path / CONFIG_FILE, checkpoint_fix(path))
    policy_type = config_json.get("type") if isinstance(config_json, dict) else None
    if policy_type != TCNPolicy.name:
        raise RtcnError(f"{path} holds a {policy_type!r} policy, not a {TCNPolicy.name!r} one")
    check_checkpoint_files(path)
    config = PreTrainedConfig.from_pretrained(path)
    config.device = device
    policy = TCNPolicy.from_pretrained(path, config=config)
    preprocessor, postprocessor = make_pre_post_processors(
        config,
        pretrained_path=str(path),
        preprocessor_overrides={"device_processor": {"device": device}},
    )
    return TCNRunner(policy=policy, preprocessor=preprocessor, postprocessor=postprocessor)
