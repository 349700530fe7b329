"""The eval's numbers against a hand computation on a small synthetic case: pooling over frames of episodes
of unequal length, median and p95, the source x target matrix's orientation and imitation / floor."""

from dataclasses import asdict

import numpy as np
import pytest

from rtcn.eval.cross_robot import MEAN_POSITION, PathErrors, _aggregate
from rtcn.eval.metrics_schema import Aggregate, Alignment
from rtcn.metrics import error_stats_cm


def path_off_by(cm: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """(achieved, reference): the achieved path sits `cm[i]` centimetres from the reference at frame i."""
    reference = np.tile([0.3, -0.1, 0.9], (len(cm), 1))
    direction = np.array([2.0, -1.0, 2.0]) / 3.0  # unit length
    return reference + np.outer(np.asarray(cm) / 100.0, direction), reference


def test_error_stats_by_hand():
    # Distances 1, 2, 2, 2, 3, 10 cm: median 2; p95 at rank 0.95 * 5 = 4.75 between 3 and 10 -> 8.25.
    stats = error_stats_cm(*path_off_by([3, 2, 10, 1, 2, 2]))
    assert stats == pytest.approx({"mean": 20 / 6, "median": 2.0, "p95": 8.25, "max": 10.0})


@pytest.fixture()
def synthetic() -> Aggregate:
    """Panda's episode has 2 frames, Sawyer's 4; each is imitated by both robots."""
    errors = PathErrors()
    prediction = {"Panda": [1, 3], "Sawyer": [2, 2, 2, 10]}
    imitation = {("Panda", "Panda"): 1, ("Panda", "Sawyer"): 5, ("Sawyer", "Panda"): 7, ("Sawyer", "Sawyer"): 2}
    floor = {("Panda", "Panda"): 0.5, ("Panda", "Sawyer"): 1, ("Sawyer", "Panda"): 1.5, ("Sawyer", "Sawyer"): 0.5}
    frames = {"Panda": 2, "Sawyer": 4}
    for source, cm in prediction.items():
        errors.add("prediction", source, None, *path_off_by(cm))
        errors.add(f"{MEAN_POSITION}/prediction", source, None, *path_off_by([20] * frames[source]))
    align = {}
    for (source, target), cm in imitation.items():
        errors.add("imitation", source, target, *path_off_by([cm] * frames[source]))
        errors.add("floor", source, target, *path_off_by([floor[source, target]] * frames[source]))
        errors.add(f"{MEAN_POSITION}/imitation", source, target, *path_off_by([21] * frames[source]))
        align[("imitation", source, target)] = [Alignment(kendall_tau=0.2, alignment_error=0.1 * cm)]
    align[("imitation", "Panda", "Sawyer")].append(Alignment(kendall_tau=0.6, alignment_error=0.0))
    return _aggregate(errors, align, ["Panda", "Sawyer"], ["Panda", "Sawyer"], [MEAN_POSITION])


def test_overall_pools_frames_not_episode_means(synthetic):
    overall = synthetic.overall
    # Pooled over the 6 frames: (1+3+2+2+2+10)/6; the mean of the two episode means would be (2+4)/2 = 3.
    assert asdict(overall.prediction_cm) == pytest.approx({"mean": 20 / 6, "median": 2.0, "p95": 8.25, "max": 10.0})
    # Imitation frames: Panda's 2 frames x (1, 5), Sawyer's 4 frames x (7, 2).
    assert overall.imitation_cm.mean == pytest.approx((2 * 1 + 2 * 5 + 4 * 7 + 4 * 2) / 12)
    floor_mean = (2 * 0.5 + 2 * 1 + 4 * 1.5 + 4 * 0.5) / 12
    assert overall.floor_cm.mean == pytest.approx(floor_mean)
    assert overall.imitation_over_floor == pytest.approx((48 / 12) / floor_mean)
    assert overall.baselines[MEAN_POSITION].prediction_cm.mean == pytest.approx(20.0)
    assert overall.baselines[MEAN_POSITION].imitation_cm.mean == pytest.approx(21.0)


def test_by_source_and_by_pair(synthetic):
    assert synthetic.by_source["Sawyer"].prediction_cm.mean == pytest.approx(4.0)
    assert synthetic.by_source["Panda"].imitation_cm.mean == pytest.approx(3.0)  # (1 + 5) / 2
    pair = synthetic.pair("Panda", "Sawyer")
    assert pair.imitation_cm.mean == pytest.approx(5.0) and pair.floor_cm.mean == pytest.approx(1.0)
    assert "prediction_cm" not in pair.to_json()  # a prediction does not depend on the target
    assert asdict(pair.embedding) == pytest.approx({"kendall_tau": 0.4, "alignment_error": 0.25})


def test_matrix_rows_are_sources_and_columns_targets(synthetic):
    matrix = synthetic.matrix
    assert matrix.sources == ["Panda", "Sawyer"] and matrix.targets == ["Panda", "Sawyer"]
    # Panda -> Sawyer is 5 cm and Sawyer -> Panda 7 cm: a transposed matrix would swap them.
    np.testing.assert_allclose(matrix.imitation_mean_cm, [[1, 5], [7, 2]])
    np.testing.assert_allclose(matrix.floor_mean_cm, [[0.5, 1], [1.5, 0.5]])
    np.testing.assert_allclose(matrix.baselines[MEAN_POSITION], [[21, 21], [21, 21]])


def test_missing_pair_is_none_not_zero():
    errors = PathErrors()
    errors.add("prediction", "Panda", None, *path_off_by([1.0]))
    errors.add("imitation", "Panda", "Sawyer", *path_off_by([4.0]))
    errors.add("floor", "Panda", "Sawyer", *path_off_by([2.0]))
    matrix = _aggregate(errors, {}, ["Panda"], ["Panda", "Sawyer"], []).matrix
    assert matrix.imitation_mean_cm == [[None, pytest.approx(4.0)]]
