"""`--env.type=rtcn_imitation`: the cross-robot imitation task as a LeRobot env, for `lerobot-eval`.

Only the config lives here (cheap to import while LeRobot scans plugins); the simulator-backed env is
built lazily by gymnasium from the registered entry point.
"""

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import gymnasium as gym
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

from rtcn.data.features import ACTION_NAMES, STATE_NAMES
from rtcn.sim.live_filter import LIVE_NOISE_RATIO

if TYPE_CHECKING:
    from rtcn.data.index import DatasetIndex

GYM_NAMESPACE = "rtcn"
GYM_TASK = "CrossRobotImitation-v0"

if f"{GYM_NAMESPACE}/{GYM_TASK}" not in gym.registry:
    gym.register(id=f"{GYM_NAMESPACE}/{GYM_TASK}", entry_point="rtcn.envs.imitation:CrossRobotImitationEnv")


@EnvConfig.register_subclass("rtcn_imitation")
@dataclass
class RtcnImitationEnvConfig(EnvConfig):
    """Watch `source_robot`'s episodes from the dataset at `root`, act with `target_robot` in robosuite.

    Rollout i, seeded s, replays source episode `episodes[s % len(episodes)]` (default: every episode of
    the source robot), so `--seed=0 --eval.n_episodes=N` visits N episodes in order.
    """

    task: str | None = GYM_TASK
    fps: int = 20
    root: str | None = None
    repo_id: str | None = None
    source_robot: str = "Panda"
    target_robot: str = "Sawyer"
    episodes: list[int] | None = None
    # `is_success`: the episode's mean end-effector distance (cm) stays under this.
    success_threshold_cm: float = 3.0
    # Frames the target arm's command is led ahead of the filtered targets, to make up for its controller lag
    # (rtcn.sim.lead); unset: the target arm's measured lead; 0: the filtered target itself.
    lead: float | None = None
    # The causal target filter's process-over-measurement noise (rtcn.sim.live_filter): smaller smooths more;
    # the default is fitted on the shipped policy's predictions of training episodes.
    noise_ratio: float = LIVE_NOISE_RATIO
    features: dict[str, PolicyFeature] = field(
        default_factory=lambda: {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(len(ACTION_NAMES),)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(len(STATE_NAMES),)),
        }
    )
    features_map: dict[str, str] = field(default_factory=lambda: {ACTION: ACTION, "agent_pos": OBS_STATE})

    def __post_init__(self) -> None:
        # Image features depend on the dataset (its cameras and size); without one the env cannot run. Opened
        # once here, and handed to every env lerobot-eval makes (`gym_kwargs`), not a field: not a setting.
        self.dataset: DatasetIndex | None = None
        if self.root is not None or self.repo_id is not None:
            from rtcn.data.index import read_index

            index = self.dataset = read_index(self.root, self.repo_id)
            self.fps = index.fps
            for cam in index.cameras:
                shape = (index.image_size, index.image_size, 3)
                self.features[f"pixels/{cam}"] = PolicyFeature(type=FeatureType.VISUAL, shape=shape)
                self.features_map[f"pixels/{cam}"] = f"{OBS_IMAGES}.{cam}"
            if index.has_camera_labels:
                from rtcn.envs.camera_state import camera_state_size

                size = (camera_state_size(list(index.cameras)),)
                self.features["environment_state"] = PolicyFeature(type=FeatureType.ENV, shape=size)
                self.features_map["environment_state"] = OBS_ENV_STATE

    def get_env_processors(self):
        """The step that unpacks the source's recorded cameras from environment_state (rtcn.envs.camera_state)."""
        from lerobot.processor import PolicyProcessorPipeline

        from rtcn.envs.camera_state import CameraStateStep

        cameras = list(self.dataset.cameras) if self.dataset is not None else []
        return PolicyProcessorPipeline(steps=[CameraStateStep(cameras=cameras)]), PolicyProcessorPipeline(steps=[])

    @property
    def package_name(self) -> str:
        return "rtcn.envs"

    @property
    def gym_id(self) -> str:
        return f"{GYM_NAMESPACE}/{self.task}"

    @property
    def gym_kwargs(self) -> dict:
        return {
            "root": self.root,
            "repo_id": self.repo_id,
            "source_robot": self.source_robot,
            "target_robot": self.target_robot,
            "episodes": self.episodes,
            "success_threshold_cm": self.success_threshold_cm,
            "lead": self.lead,
            "noise_ratio": self.noise_ratio,
            "dataset": self.dataset,
        }
