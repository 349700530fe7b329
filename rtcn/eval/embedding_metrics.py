"""Embedding quality the TCN paper's way: how well nearest neighbours in embedding space align two videos.

Two videos of the same motion (robot A and robot B's imitation, or two cameras of one episode) should map
frame t of one to frame t of the other; these metrics say how far off the nearest neighbours are.
"""

import numpy as np
from scipy.stats import kendalltau


def _check_pair(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1] or len(a) < 2 or len(b) < 2:
        raise ValueError(f"expected two (T, D) embedding sequences with T >= 2, got {a.shape} and {b.shape}")
    return a, b


def nearest_neighbours(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each frame of `a` (T_a, D), the index of its nearest frame in `b` (T_b, D), Euclidean distance."""
    a, b = _check_pair(a, b)
    d2 = (a**2).sum(1)[:, None] - 2.0 * a @ b.T + (b**2).sum(1)[None, :]
    return d2.argmin(axis=1)


def alignment_error(a: np.ndarray, b: np.ndarray) -> float:
    """Mean |t - nn(t)| / T over frames of `a`, with time normalised so videos of unequal length compare.

    0 is perfect alignment; a random matching of two long videos gives about 1/3.
    """
    nn = nearest_neighbours(a, b)
    t_a = np.arange(len(a)) / (len(a) - 1)
    t_b = nn / (len(b) - 1)
    return float(np.abs(t_a - t_b).mean())


def nn_kendall_tau(a: np.ndarray, b: np.ndarray) -> float:
    """Kendall's tau between frame order in `a` and the order of its nearest neighbours in `b`.

    1 when the neighbours advance monotonically with time, -1 when reversed; 0 for a constant matching
    (no information), where scipy would return NaN.
    """
    nn = nearest_neighbours(a, b)
    if np.all(nn == nn[0]):
        return 0.0
    return float(kendalltau(np.arange(len(nn)), nn).statistic)


def alignment_stats(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """Both metrics for one video pair, the shape stored in metrics.json."""
    return {"alignment_error": alignment_error(a, b), "kendall_tau": nn_kendall_tau(a, b)}


def cosine_similarity_matrix(x: np.ndarray) -> np.ndarray:
    """(T, D) embeddings -> (T, T) frame-by-frame cosine similarity."""
    x = np.asarray(x, dtype=np.float64)
    unit = x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)
    return unit @ unit.T


def pca_3d(x: np.ndarray) -> np.ndarray:
    """(T, D) -> (T, 3) projection on the top three principal components (zero-padded when D < 3)."""
    x = np.asarray(x, dtype=np.float64)
    centred = x - x.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    proj = centred @ vt[:3].T
    return np.pad(proj, ((0, 0), (0, 3 - proj.shape[1])))
