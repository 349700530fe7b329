"""The shipped default policy (rtcn/pretrained) loads and reads the end-effector position on episodes it has
never seen (a fresh collection with a seed of its own, every arm, every-frame randomization) about as well as
its model card says it reads its held-out episodes."""

import numpy as np
from conftest import collect_tiny

from rtcn.data.episodes import load_episode
from rtcn.data.index import read_index
from rtcn.policies.tcn.inference import load_tcn
from rtcn.pretrained import DEFAULT_POLICY
from rtcn.robots import DEFAULT_ROBOTS

# The fresh sample is 30 frames of one episode per arm against the card's held-out episodes (4 per arm x 60
# frames): its median may sit this far above the card's and still be the same model on the same task.
CARD_MARGIN = 1.5


def card_raw_median_cm() -> float:
    """The frame-by-frame (raw) prediction median of the card's evaluation table."""
    for line in (DEFAULT_POLICY / "README.md").read_text().splitlines():
        if line.startswith("| prediction (smoothed) |"):
            cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
            return float(cells[6])  # error, mean, median, p95, max, raw mean, raw median
    raise AssertionError("the card has no smoothed prediction row")


def test_shipped_policy_reads_fresh_episodes_as_its_card_says(tmp_path):
    runner = load_tcn(DEFAULT_POLICY)
    _, root = collect_tiny(tmp_path / "fresh", "local/rtcn_fresh", frames=30, image_size=128, seed=4242)
    assert set(read_index(root).robots) == set(DEFAULT_ROBOTS)
    predicted, true = [], []
    for ep in range(len(read_index(root).robots)):
        episode = load_episode(root, ep)
        predicted.append(runner.predict_eef(episode.images, camera_labels=episode.camera_labels))
        true.append(episode.eef_pos)
    predicted, true = np.concatenate(predicted), np.concatenate(true)
    error_cm = 100 * np.median(np.linalg.norm(predicted - true, axis=1))
    # The mean-position baseline: the training data's mean position, which the policy carries as target_mean.
    baseline_cm = 100 * np.median(np.linalg.norm(true - runner.policy.target_mean[:3].numpy(), axis=1))
    card_cm = card_raw_median_cm()
    assert error_cm <= CARD_MARGIN * card_cm, f"raw median {error_cm:.2f} cm, card {card_cm:.2f} cm"
    assert error_cm < 0.2 * baseline_cm, f"raw median {error_cm:.2f} cm vs mean position {baseline_cm:.2f} cm"
