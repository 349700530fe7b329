"""The shipped default policy (rtcn/pretrained) loads and reads the end-effector position on episodes it has
never seen: a fresh collection with a seed of its own, every arm, every-frame randomization."""

import numpy as np
from conftest import collect_tiny

from rtcn.data.episodes import load_episode
from rtcn.data.index import read_index
from rtcn.policies.tcn.inference import load_tcn
from rtcn.pretrained import DEFAULT_POLICY


def test_shipped_policy_beats_the_mean_position_on_fresh_episodes(tmp_path):
    runner = load_tcn(DEFAULT_POLICY)
    _, root = collect_tiny(tmp_path / "fresh", "local/rtcn_fresh", frames=30, image_size=128, seed=4242)
    predicted, true = [], []
    for ep in range(len(read_index(root).robots)):
        episode = load_episode(root, ep)
        predicted.append(runner.predict_eef(episode.images))
        true.append(episode.eef_pos)
    predicted, true = np.concatenate(predicted), np.concatenate(true)
    # The mean-position baseline: the training data's mean position, which the policy carries as target_mean.
    mean_position = runner.policy.target_mean[:3].numpy()
    baseline = np.median(np.linalg.norm(true - mean_position, axis=1))
    error = np.median(np.linalg.norm(predicted - true, axis=1))
    assert error < 0.5 * baseline, f"median {error * 100:.1f} cm vs mean position {baseline * 100:.1f} cm"
