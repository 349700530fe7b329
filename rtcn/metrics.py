"""Distances between end-effector paths, reported in centimetres."""

import numpy as np


def error_stats_cm(achieved: np.ndarray, reference: np.ndarray) -> dict[str, float]:
    """Per-frame Euclidean distance (T, 3) vs (T, 3) in metres -> mean/median/p95/max in cm."""
    achieved, reference = np.asarray(achieved, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    if achieved.shape != reference.shape or achieved.ndim != 2 or achieved.shape[1] != 3:
        raise ValueError(f"expected two (T, 3) paths, got {achieved.shape} and {reference.shape}")
    return distance_stats(np.linalg.norm(achieved - reference, axis=1) * 100.0)


def distance_stats(d: np.ndarray) -> dict[str, float]:
    """mean/median/p95/max of per-frame distances, in their own unit (NaN for none)."""
    if len(d) == 0:
        return dict.fromkeys(("mean", "median", "p95", "max"), float("nan"))
    return {
        "mean": float(d.mean()),
        "median": float(np.median(d)),
        "p95": float(np.percentile(d, 95)),
        "max": float(d.max()),
    }
