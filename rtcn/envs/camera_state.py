"""The source video's recorded cameras through lerobot-eval, which hands a policy only pixels, `agent_pos` and
`environment_state`: the env packs each frame's cameras into `environment_state`, and the env processor step
unpacks them into the `observation.cameras.<cam>.<label>` features the keypoint reader triangulates through.

Only the cameras travel (intrinsics, extrinsics), not the recorded gripper pixel: that is the answer.
"""

from dataclasses import dataclass, field

import numpy as np
import torch
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.processor import ObservationProcessorStep, ProcessorStepRegistry
from lerobot.utils.constants import OBS_ENV_STATE

from rtcn.data.features import CAMERA_LABEL_NAMES, EXTRINSICS, INTRINSICS, camera_label_key

CAMERA_STATE_LABELS = [INTRINSICS, EXTRINSICS]  # the order of each camera's slice of environment_state


def camera_state_size(cameras: list[str]) -> int:
    return len(cameras) * sum(len(CAMERA_LABEL_NAMES[label]) for label in CAMERA_STATE_LABELS)


def pack_camera_state(camera_labels: dict[str, np.ndarray], cameras: list[str], t: int) -> np.ndarray:
    """Frame t's cameras (`Episode.camera_labels`) -> the flat (camera_state_size,) float32 environment_state."""
    parts = [camera_labels[camera_label_key(cam, label)][t] for cam in cameras for label in CAMERA_STATE_LABELS]
    return np.concatenate(parts).astype(np.float32)


@ProcessorStepRegistry.register(name="rtcn_camera_state")
@dataclass
class CameraStateStep(ObservationProcessorStep):
    """`observation.environment_state` (B, camera_state_size) -> each camera's intrinsics and extrinsics."""

    cameras: list[str] = field(default_factory=list)

    def observation(self, observation: dict) -> dict:
        state = observation.pop(OBS_ENV_STATE, None)
        if state is None:
            return observation
        state = torch.as_tensor(state).reshape(-1, camera_state_size(self.cameras))
        start = 0
        for cam in self.cameras:
            for label in CAMERA_STATE_LABELS:
                n = len(CAMERA_LABEL_NAMES[label])
                observation[camera_label_key(cam, label)] = state[:, start : start + n]
                start += n
        return observation

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        # The camera labels are not policy input features (TCNConfig.check_camera_labels): nothing to declare.
        return features

    def get_config(self) -> dict:
        return {"cameras": list(self.cameras)}
