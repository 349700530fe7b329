"""`lerobot-eval --env.type=rtcn_imitation` with several rollouts in batches of two (LeRobot's vector envs)."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import run_lerobot_eval
from lerobot.utils.constants import OBS_ENV_STATE

import rtcn.envs  # noqa: F401  (registers the gym id)
from rtcn.data.episodes import load_episode
from rtcn.data.features import EEF_PIXEL, EXTRINSICS, INTRINSICS, camera_label_key
from rtcn.envs.configuration import GYM_NAMESPACE, GYM_TASK, RtcnImitationEnvConfig
from rtcn.policies.tcn.inference import load_tcn
from rtcn.pretrained import DEFAULT_POLICY
from rtcn.sim.lead import CONTROLLER_LEAD_FRAMES


def single_env_sum_rewards(root, repo_id, source: str, target: str, seeds: list[int]) -> dict[int, float]:
    """Each seed's rollout, one env at a time, with the policy's per-frame predictions as the actions."""
    runner = load_tcn(DEFAULT_POLICY)
    env = gym.make(f"{GYM_NAMESPACE}/{GYM_TASK}", root=root, repo_id=repo_id, source_robot=source, target_robot=target)
    sums = {}
    for seed in seeds:
        _, info = env.reset(seed=seed)
        episode = load_episode(root, info["episode_index"], repo_id)
        predicted = runner.predict_eef(episode.images, camera_labels=episode.camera_labels)
        rewards = [env.step(np.append(target_pos, -1.0))[1] for target_pos in predicted]  # the held gripper
        sums[seed] = float(np.sum(rewards))
    env.close()
    return sums


def test_lerobot_eval_runs_several_episodes_in_batches(two_episode_dataset, tmp_path):
    """3 rollouts in batches of 2 (a full batch, then a partial one): rollout i, seeded i, imitates source
    episode i % 2, and each gets the reward that rollout gets from a single env. The vector env is LeRobot's
    SyncVectorEnv: its AsyncVectorEnv runs the same envs in worker processes, at several times the cost here."""
    repo_id, root = two_episode_dataset
    out = tmp_path / "lerobot_eval"
    batches = ["--eval.n_episodes=3", "--eval.batch_size=2", "--eval.use_async_envs=false"]
    info = run_lerobot_eval(DEFAULT_POLICY, root, repo_id, out, "Panda", "IIWA", *batches)
    metrics = info["per_task"][0]["metrics"]
    assert len(metrics["sum_rewards"]) == 3 and len(metrics["successes"]) == 3

    expected = single_env_sum_rewards(root, repo_id, "Panda", "IIWA", seeds=[0, 1])
    assert abs(expected[0] - expected[1]) > 0.5  # the two source episodes are told apart by their reward
    for seed, sum_reward in enumerate(metrics["sum_rewards"]):
        assert sum_reward == pytest.approx(expected[seed % 2], abs=1e-3), (seed, metrics["sum_rewards"], expected)
    assert len(list((out / "videos").rglob("*.mp4"))) >= 3


def test_env_watches_and_acts_with_the_new_arms(tiny_dataset):
    """UR5e (6 joints) watched, Kinova3 acting: the env's state keeps the one 8-slot layout, and the target
    follows the source's true path to within a few cm."""
    repo_id, root = tiny_dataset
    env = gym.make(
        f"{GYM_NAMESPACE}/{GYM_TASK}", root=root, repo_id=repo_id, source_robot="UR5e", target_robot="Kinova3"
    )
    obs, info = env.reset(seed=0)
    episode = load_episode(root, info["episode_index"], repo_id)
    assert obs["agent_pos"].shape == (8,)
    preprocessor, _ = RtcnImitationEnvConfig(root=str(root), repo_id=repo_id).get_env_processors()
    for t, target_pos in enumerate(episode.eef_pos):
        _assert_carries_the_recorded_cameras(preprocessor, obs, episode, t)
        obs, _, terminated, _, info = env.step(np.append(target_pos, -1.0))
    assert terminated and obs["agent_pos"].shape == (8,)
    assert info["mean_distance_cm"] < 2.0, info
    env.close()


def _assert_carries_the_recorded_cameras(preprocessor, obs: dict, episode, t: int) -> None:
    """Frame t's environment_state, through the env config's processor step as lerobot-eval batches it, is the
    source's recorded intrinsics and extrinsics of frame t and nothing else (not the gripper's recorded pixel)."""
    batch = preprocessor({OBS_ENV_STATE: torch.from_numpy(obs["environment_state"])[None]})
    expected = {camera_label_key(cam, label) for cam in episode.cameras for label in (INTRINSICS, EXTRINSICS)}
    assert set(batch) >= expected and OBS_ENV_STATE not in batch
    assert not any(key.endswith(EEF_PIXEL) for key in batch)
    for key in expected:
        np.testing.assert_array_equal(batch[key][0].numpy(), episode.camera_labels[key][t].astype(np.float32))


def test_live_lead_leads_the_filtered_targets_and_lowers_the_error(tiny_dataset):
    """By default the env commands each target through the live filter, led by the arm's measured lead along
    the filter's velocity; following the source's recorded path that way, the target arm tracks it closer than
    at lead 0, where it is commanded the filtered target itself."""
    repo_id, root = tiny_dataset
    means = {}
    for lead in (None, 0.0):
        env = gym.make(
            f"{GYM_NAMESPACE}/{GYM_TASK}",
            root=root,
            repo_id=repo_id,
            source_robot="Sawyer",
            target_robot="Sawyer",
            lead=lead,
        )
        env.reset(seed=0)
        true = env.unwrapped._episode.eef_pos
        for t in range(len(true)):
            _, _, done, _, info = env.step(np.append(true[t], -1.0))
        assert done and info["lead_frames"] == (CONTROLLER_LEAD_FRAMES["Sawyer"] if lead is None else 0.0)
        means[lead] = info["mean_distance_cm"]
        env.close()
    assert means[None] < 0.9 * means[0.0], means
