"""Smoothing of predicted paths before the replay: removes per-frame jitter without lagging the path."""

import numpy as np
import pytest

from rtcn.errors import RtcnError
from rtcn.eval.smoothing import smooth_path


def test_smoothing_removes_jitter_without_delay():
    t = np.arange(120) / 20.0
    true = np.stack([0.1 * np.sin(2 * np.pi * 0.4 * t), 0.05 * np.cos(2 * np.pi * 0.3 * t), 1.0 + 0.02 * t], axis=1)
    noisy = true + np.random.default_rng(0).normal(0, 0.01, true.shape)
    smooth = smooth_path(noisy, fps=20, cutoff_hz=2.0)
    raw_err = np.linalg.norm(noisy - true, axis=1).mean()
    assert np.linalg.norm(smooth - true, axis=1).mean() < 0.6 * raw_err
    # Zero phase: a clean slow path passes through unchanged, not shifted in time.
    np.testing.assert_allclose(smooth_path(true, fps=20, cutoff_hz=2.0), true, atol=2e-3)


def test_zero_cutoff_returns_the_raw_path_and_bad_cutoffs_are_refused():
    path = np.random.default_rng(1).normal(size=(30, 3))
    assert smooth_path(path, fps=20, cutoff_hz=0) is path
    for bad in (-1.0, 10.0, 15.0):
        with pytest.raises(RtcnError, match=rf"cutoff must be 0 \(off\) or in \(0, 10\) Hz at 20 fps, got {bad:g}"):
            smooth_path(path, fps=20, cutoff_hz=bad)
