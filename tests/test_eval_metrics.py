"""Embedding and path metrics on synthetic arrays whose answers are known."""

import numpy as np
import pytest

from rtcn.eval.embedding_metrics import (
    alignment_error,
    alignment_stats,
    cosine_similarity_matrix,
    nearest_neighbours,
    nn_kendall_tau,
    pca_3d,
)
from rtcn.metrics import error_stats_cm


def _curve(t: int, dim: int = 8, seed: int = 0) -> np.ndarray:
    """A smooth non-self-intersecting path in embedding space: distinct frames, neighbours close in time."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, t)[:, None]
    return np.concatenate([s, np.sin(3 * s)], axis=1) @ rng.normal(size=(2, dim))


def test_identical_sequences_align_perfectly():
    emb = _curve(20)
    assert alignment_error(emb, emb) == 0.0
    assert nn_kendall_tau(emb, emb) == pytest.approx(1.0)
    np.testing.assert_array_equal(nearest_neighbours(emb, emb), np.arange(20))


def test_reversed_sequence_has_tau_minus_one_and_known_error():
    emb = _curve(11)
    assert nn_kendall_tau(emb, emb[::-1]) == pytest.approx(-1.0)
    # frame t matches frame 10 - t: mean over t = 0..10 of |t - (10 - t)| / 10
    expected = np.mean(np.abs(np.arange(11) - (10 - np.arange(11))) / 10)
    assert alignment_error(emb, emb[::-1]) == pytest.approx(expected)


def test_time_stretched_copy_is_monotone_with_small_error():
    slow = _curve(40)
    fast = slow[::2]  # same motion at twice the speed: frame t of slow matches t // 2 of fast
    assert nn_kendall_tau(slow, fast) > 0.95
    assert alignment_error(slow, fast) < 0.05


def test_constant_matching_gives_tau_zero_not_nan():
    a = _curve(10)
    b = np.stack([a[3]] * 5)
    assert nn_kendall_tau(a, b) == 0.0
    # Every frame of `a` matches b's first frame (all tie): t/(T-1) - 0 averages to one half.
    assert alignment_stats(a, b) == {"alignment_error": pytest.approx(0.5), "kendall_tau": 0.0}


def test_shape_mismatch_is_rejected():
    with pytest.raises(ValueError, match="embedding sequences"):
        alignment_error(np.zeros((5, 4)), np.zeros((5, 3)))


def test_cosine_similarity_matrix_is_one_on_diagonal_and_sign_aware():
    x = np.array([[1.0, 0.0], [0.0, 2.0], [-3.0, 0.0]])
    sim = cosine_similarity_matrix(x)
    np.testing.assert_allclose(np.diag(sim), 1.0)
    assert sim[0, 1] == pytest.approx(0.0)
    assert sim[0, 2] == pytest.approx(-1.0)


def test_pca_recovers_a_planar_curve_and_pads_low_dims():
    emb = _curve(30, dim=16)  # rank 2 after centring
    proj = pca_3d(emb)
    assert proj.shape == (30, 3)
    np.testing.assert_allclose(proj[:, 2], 0.0, atol=1e-9)
    assert pca_3d(np.random.default_rng(0).normal(size=(6, 2))).shape == (6, 3)


def test_error_stats_on_known_offset():
    path = np.random.default_rng(0).normal(size=(25, 3))
    stats = error_stats_cm(path + np.array([0.03, 0.0, 0.04]), path)  # 5 cm everywhere
    for key in ("mean", "median", "p95", "max"):
        assert stats[key] == pytest.approx(5.0)
