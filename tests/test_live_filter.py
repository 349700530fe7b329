"""The live env's causal target filter (rtcn.sim.live_filter): it never reads ahead, it leads a steady motion by
exactly the lead and it averages a predictor's jitter out (the env commanding robot B with it:
tests/test_eval_cross_robot.py)."""

import numpy as np
import pytest

from rtcn.errors import RtcnError
from rtcn.sim.live_filter import LIVE_NOISE_RATIO, LeadFilter, filter_path


def noisy_path(frames: int = 80, jitter: float = 0.01, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A smooth path in metres (a slow curve) and the same with per-frame jitter, as a policy predicts it."""
    t = np.arange(frames, dtype=np.float64)
    smooth = np.stack([0.1 * np.sin(t / 12), 0.05 * np.cos(t / 9), 0.8 + 0.002 * t], axis=1)
    return smooth, smooth + np.random.default_rng(seed).normal(0, jitter, smooth.shape)


def test_a_command_never_depends_on_a_later_prediction():
    _, predicted = noisy_path()
    commands = filter_path(predicted, lead=0.6)
    for k in (1, 10, 40, 79):
        changed = predicted.copy()
        changed[k:] += np.random.default_rng(k).normal(0, 0.2, changed[k:].shape)
        moved = filter_path(changed, lead=0.6)
        np.testing.assert_array_equal(moved[:k], commands[:k])
        assert not np.allclose(moved[k], commands[k])  # the changed frame itself does count


def test_a_steady_motion_is_led_by_exactly_the_lead():
    """On a constant-velocity path the filter's state is the motion itself: from the second target on, the
    command is where the path will be `lead` frames later; lead 0 is the target itself."""
    path = np.array([0.1, -0.2, 0.9]) + np.arange(30)[:, None] * np.array([0.004, 0.001, -0.002])
    np.testing.assert_allclose(filter_path(path, lead=0.6)[1:], path[1:] + 0.6 * (path[1] - path[0]), atol=1e-6)
    np.testing.assert_allclose(filter_path(path, lead=0.0)[1:], path[1:], atol=1e-6)


def test_it_averages_the_jitter_out_and_a_large_noise_ratio_follows_each_target():
    smooth, predicted = noisy_path()

    def error(path: np.ndarray) -> float:
        return float(np.linalg.norm(path[10:] - smooth[10:], axis=1).mean())

    raw = error(predicted)
    assert error(filter_path(predicted, 0.0, noise_ratio=0.01)) < 0.6 * raw
    assert error(filter_path(predicted, 0.0)) < 0.9 * raw  # the default trusts each target more
    assert error(filter_path(predicted, 0.0, noise_ratio=1e6)) == pytest.approx(raw, rel=1e-3)


def test_the_filter_restarts_on_reset():
    _, predicted = noisy_path(frames=20)
    live = LeadFilter(0.6, LIVE_NOISE_RATIO)
    first = [live.update(p) for p in predicted]
    live.reset()
    np.testing.assert_array_equal([live.update(p) for p in predicted], first)


@pytest.mark.parametrize("ratio", [0.0, -1.0, float("nan"), float("inf")])
def test_a_bad_noise_ratio_is_named(ratio):
    with pytest.raises(RtcnError, match=f"live filter noise ratio must be a finite number > 0, got {ratio}"):
        LeadFilter(0.6, ratio)
