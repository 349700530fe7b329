"""The default set-up learns: through the real lerobot-train loop, on a small real dataset, the held-out
end-effector error ends far below the mean-position baseline, which a policy that learned nothing matches.

Accuracy figures live in docs/learning.md and the benchmark; this only guards against "predicts the mean".
"""

import numpy as np
from conftest import collect_tiny

from rtcn.data.episodes import load_episode
from rtcn.runs.checkpoint import load_checkpoint
from rtcn.runs.train import run_training

EPISODES = 5  # the last one is held out (eval_split 0.2)


def test_default_setup_beats_the_mean_position_on_a_held_out_episode(tmp_path):
    # One arm, no randomization, one camera, a narrow encoder: the easy case, so a short run suffices (a step
    # decodes each sample's frames from video: one camera halves it; 200 steps with one end further below the
    # baseline than 300 steps with two did).
    repo_id, root = collect_tiny(
        tmp_path / "data",
        "local/rtcn_learns",
        robots=["Panda"],
        episodes=EPISODES,
        frames=40,
        randomize="none",
        cameras=["front"],
    )
    run = run_training(
        root,
        repo_id,
        tmp_path / "run",
        steps=200,
        batch_size=16,
        loss="supervised",
        overrides=["--policy.conv_channels=16", "--dataset.eval_split=0.2", "--num_workers=0", "--save_freq=200"],
        quiet=True,
    )
    _, runner = load_checkpoint(run)
    train = np.concatenate([load_episode(root, ep).eef_pos for ep in range(EPISODES - 1)])
    held_out = load_episode(root, EPISODES - 1)
    baseline = np.median(np.linalg.norm(held_out.eef_pos - train.mean(axis=0), axis=1))
    error = np.median(np.linalg.norm(runner.predict_eef(held_out.images) - held_out.eef_pos, axis=1))
    assert error < 0.5 * baseline, f"held-out median {error * 100:.1f} cm vs mean position {baseline * 100:.1f} cm"
