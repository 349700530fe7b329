"""The gymnasium env behind `rtcn_imitation`: source robot's recorded frames in, target robot's motion out.

Step t shows the policy the source episode's frame t (every camera, and the cameras as recorded for that frame,
which the keypoint reader triangulates through: rtcn.envs.camera_state) and the target arm's state; the action
is the target's absolute world-frame end-effector target (x, y, z, gripper), executed as `rtcn replay`
does: before the first step the arm moves, unrecorded, from its home pose to the first target. Reward is minus the distance in cm between the target's achieved
end-effector position and the source's recorded one, so lerobot-eval's `avg_sum_reward / T` is minus the
mean imitation error that `rtcn eval` reports.

Live lag compensation: `rtcn eval` smooths the whole predicted path and commands B `lead` frames ahead on it
(rtcn.sim.lead), which needs the future; here the policy's targets arrive one frame at a time, so they go
through a causal filter (rtcn.sim.live_filter.LeadFilter) whose position and velocity give the command `lead`
frames ahead. `rtcn eval` reports the same filter's path as its `causal` row: what this env gets.
"""

from pathlib import Path

import gymnasium as gym
import numpy as np

from rtcn.data.episodes import Episode, EpisodeReader
from rtcn.data.features import ACTION_NAMES, STATE_NAMES
from rtcn.data.index import DatasetIndex
from rtcn.envs.camera_state import camera_state_size, pack_camera_state
from rtcn.errors import RtcnError
from rtcn.robots import check_robots, check_targets, robot_task
from rtcn.sim.env import ArmSim
from rtcn.sim.lead import resolve_lead
from rtcn.sim.live_filter import LIVE_NOISE_RATIO, LeadFilter
from rtcn.sim.replay import settle
from rtcn.video import side_by_side


class CrossRobotImitationEnv(gym.Env):
    """One source episode per rollout; one persistent target `ArmSim`, reset (deterministically) per rollout."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        root: str | Path | None,
        source_robot: str,
        target_robot: str,
        repo_id: str | None = None,
        episodes: list[int] | None = None,
        success_threshold_cm: float = 3.0,
        render_mode: str = "rgb_array",
        lead: float | None = None,
        noise_ratio: float = LIVE_NOISE_RATIO,
        dataset: DatasetIndex | None = None,
    ):
        """`dataset`: the one `root`/`repo_id` name, when the caller has opened it (the env config, under
        lerobot-eval); else the env opens it."""
        if root is None and repo_id is None:
            raise RtcnError("rtcn_imitation needs the source dataset: pass --env.root=DIR or --env.repo_id=USER/NAME")
        check_robots([source_robot])
        check_targets([target_robot])
        self._reader = EpisodeReader.open(root, repo_id) if dataset is None else EpisodeReader(dataset)
        self.index = self._reader.index
        of_source = self.index.episodes_of([source_robot])
        self.episodes = self.index.check_episodes(list(episodes)) if episodes else of_source
        wrong = [ep for ep in self.episodes if ep not in of_source]
        if not self.episodes or wrong:
            raise RtcnError(
                f"episodes {wrong or '(none)'} are not {source_robot} episodes; "
                f"{source_robot} episodes in {self.index.root}: {of_source}"
            )
        self.source_robot, self.target_robot = source_robot, target_robot
        # Frames ahead the target is led (None: the target arm's measured controller lag; 0: off).
        self.lead = resolve_lead(target_robot, self.index.fps, lead)
        self.filter = LeadFilter(self.lead, noise_ratio)
        self.success_threshold_cm = success_threshold_cm
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.index.fps}
        # Read by lerobot's rollout (`env.call(...)`): its step budget and the task string policies may use.
        self._max_episode_steps = max(self.index.lengths[ep] for ep in self.episodes)
        self.task = self.task_description = robot_task(source_robot)

        size = self.index.image_size
        image = gym.spaces.Box(0, 255, (size, size, 3), np.uint8)
        spaces = {
            "pixels": gym.spaces.Dict({cam: image for cam in self.index.cameras}),
            "agent_pos": gym.spaces.Box(-np.inf, np.inf, (len(STATE_NAMES),), np.float32),
        }
        if self.index.has_camera_labels:  # the source's recorded cameras, for the keypoint reader
            size_state = (camera_state_size(list(self.index.cameras)),)
            spaces["environment_state"] = gym.spaces.Box(-np.inf, np.inf, size_state, np.float32)
        self.observation_space = gym.spaces.Dict(spaces)
        self.action_space = gym.spaces.Box(-np.inf, np.inf, (len(ACTION_NAMES),), np.float32)
        # The target is rendered from the first camera only, for `render()` (lerobot-eval's videos).
        self.sim = ArmSim(target_robot, cameras=[self.index.cameras[0]], image_size=size, control_freq=self.index.fps)
        self._episode: Episode | None = None
        self._slot = 0

    @property
    def episode_index(self) -> int:
        return self.episodes[self._slot]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Seeded resets pick the source episode; an unseeded one (gymnasium's autoreset) replays it."""
        super().reset(seed=seed)
        if seed is not None:
            self._slot = seed % len(self.episodes)
        if self._episode is None or self._episode.index != self.episode_index:
            self._episode = self._reader.read(self.episode_index)
        self._t, self._distances_cm = 0, []
        self.filter.reset()
        self._frame = self.sim.reset()
        return self._observation(), {"episode_index": self.episode_index}

    def step(self, action: np.ndarray):
        action = np.asarray(action, dtype=np.float64)
        command = self.filter.update(action[:3])
        if self._t == 0:
            settle(self.sim, command, float(action[3]), self.index.fps)
        self._frame = self.sim.step(command, float(action[3]))
        true_pos = self._episode.eef_pos[self._t]
        distance_cm = float(np.linalg.norm(self._frame.eef_pos - true_pos) * 100.0)
        self._distances_cm.append(distance_cm)
        self._t += 1
        terminated = self._t >= len(self._episode.eef_pos)
        mean_cm = float(np.mean(self._distances_cm))
        info = {
            "episode_index": self.episode_index,
            "distance_cm": distance_cm,
            "mean_distance_cm": mean_cm,
            "lead_frames": self.lead,
            "is_success": bool(terminated and mean_cm < self.success_threshold_cm),
        }
        return self._observation(), -distance_cm, terminated, False, info

    def _observation(self) -> dict:
        t = min(self._t, len(self._episode.eef_pos) - 1)  # the terminal observation repeats the last frame
        observation = {
            "pixels": {cam: self._episode.images[cam][t] for cam in self.index.cameras},
            "agent_pos": self._frame.state.astype(np.float32),
        }
        if self.index.has_camera_labels:
            cameras = list(self.index.cameras)
            observation["environment_state"] = pack_camera_state(self._episode.camera_labels, cameras, t)
        return observation

    def render(self) -> np.ndarray:
        """The source frame being imitated next to the target arm now, from the first camera."""
        cam = self.index.cameras[0]
        t = min(self._t, len(self._episode.eef_pos) - 1)
        panels = {
            self.source_robot: self._episode.images[cam][t][None],
            f"-> {self.target_robot}": self._frame.images[cam][None],
        }
        return side_by_side(panels)[0]

    def close(self) -> None:
        self.sim.close()
