"""Controller-lag compensation's arithmetic: the led path (fractional, end held) and the lead lookup's errors."""

import numpy as np
import pytest

from rtcn.errors import RtcnError
from rtcn.robots import FIXED_ROBOTS
from rtcn.sim.lead import CONTROLLER_LEAD_FRAMES, LEAD_FPS, controller_lead, lead_path, resolve_lead

# A path whose frame t is at (t^2, -t, 1): nonlinear, so interpolation is told apart from a straight line.
PATH = np.stack([np.arange(6.0) ** 2, -np.arange(6.0), np.ones(6)], axis=1)


def test_lead_zero_returns_the_path_exactly():
    rng = np.random.default_rng(0)
    path = rng.uniform(-1, 1, (50, 3))
    np.testing.assert_array_equal(lead_path(path, 0.0), path)


def test_a_whole_frame_lead_is_the_path_one_frame_later_with_its_end_held():
    np.testing.assert_array_equal(lead_path(PATH, 1.0), np.concatenate([PATH[1:], PATH[-1:]]))


def test_a_fractional_lead_interpolates_linearly_between_frames():
    led = lead_path(PATH, 0.25)
    np.testing.assert_allclose(led[:-1], 0.75 * PATH[:-1] + 0.25 * PATH[1:])
    np.testing.assert_array_equal(led[-1], PATH[-1])  # past the end: held
    # 2.5 frames ahead: between frames t + 2 and t + 3, then held for the last frames.
    np.testing.assert_allclose(lead_path(PATH, 2.5)[0], (PATH[2] + PATH[3]) / 2)
    np.testing.assert_array_equal(lead_path(PATH, 2.5)[-3:], np.repeat(PATH[-1:], 3, axis=0))


def test_every_arm_has_a_measured_lead_and_none_is_given_where_there_is_none():
    for robot in FIXED_ROBOTS:
        assert 0 < controller_lead(robot, LEAD_FPS) == CONTROLLER_LEAD_FRAMES[robot] < 4
    assert resolve_lead("Sawyer", LEAD_FPS, None) == CONTROLLER_LEAD_FRAMES["Sawyer"]
    assert resolve_lead("Sawyer", 10, 0.0) == 0.0  # an explicit lead needs no measurement at that rate


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda: controller_lead("UR5", LEAD_FPS),
            "unknown robot 'UR5'; valid: Panda, Sawyer, IIWA, Jaco, Kinova3, UR5e, Arx5, VX300S, Generated",
        ),
        (lambda: controller_lead("Sawyer", 10), "measured at 20 fps, not 10 fps; pass --lead FRAMES"),
        (lambda: resolve_lead("Panda", LEAD_FPS, -0.5), "lead must be a finite number of frames >= 0"),
        (
            lambda: lead_path(PATH, float("nan")),
            "lead must be a finite number of frames >= 0 (0: no compensation), got nan",
        ),
    ],
)
def test_bad_leads_name_the_value_and_the_valid_ones(call, message):
    with pytest.raises(RtcnError, match=message.replace("(", r"\(").replace(")", r"\)")):
        call()


def test_an_arm_without_a_measured_lead_is_named(monkeypatch):
    """An arm in ROBOTS the benchmark has not measured yet (as when one is added) gets an error naming it."""
    monkeypatch.delitem(CONTROLLER_LEAD_FRAMES, "Jaco")
    with pytest.raises(RtcnError, match="no controller lead measured for robot 'Jaco'; measured: Panda, Sawyer, IIWA"):
        controller_lead("Jaco", LEAD_FPS)
