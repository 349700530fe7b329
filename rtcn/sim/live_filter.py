"""The live path's causal target filter: a constant-velocity Kalman filter whose state gives the look-ahead.

Live (the `rtcn_imitation` env, so `lerobot-eval`), robot B gets one predicted target per frame and must be
commanded before the next one exists. A per-frame predictor's targets jitter; the filter averages the jitter
out from past and present targets only, and its velocity estimate is what leads the command by the target
arm's controller lag (rtcn.sim.lead): command = position + lead * velocity. Offline, `rtcn eval` runs the same
filter over the same predictions (`filter_path`), so the live number is reported beside the zero-phase one.

One parameter: `noise_ratio`, the process noise (white acceleration, per frame) over the measurement noise
(the predictor's per-frame jitter). Small trusts the motion model (smooth, slow to turn); large trusts each
target (the raw path). `LIVE_NOISE_RATIO` is fitted on predictions of held-out training episodes by
benchmarks/live_filter_fit.py, never on the episodes an eval watches.
"""

from dataclasses import dataclass, field

import numpy as np

from rtcn.errors import RtcnError
from rtcn.sim.lead import check_lead

# Fitted on the shipped policy's held-out training episodes (the last 4 of each arm's 40 in
# recipes/make_default_policy.sh's collection DIR: never trained on, never evaluated), imitated by the six arms:
#     python benchmarks/live_filter_fit.py --root DIR --episodes 36 37 38 39 76 ... 239
# (docs/RESULTS.md, "Live filter fit": 0.3 and 1 within 0.5%, the least imitation at 1). Refit when the shipped
# policy, the collector's motions or the control rate change.
LIVE_NOISE_RATIO = 1.0

# The velocity's variance before the second target: large, so the first two targets set it (their difference).
_INITIAL_VELOCITY_VARIANCE = 1e6


def check_noise_ratio(noise_ratio: float) -> float:
    """`noise_ratio` if it is a finite number > 0 (0 would ignore every target after the first)."""
    if not np.isfinite(noise_ratio) or noise_ratio <= 0:
        raise RtcnError(f"live filter noise ratio must be a finite number > 0, got {noise_ratio}")
    return float(noise_ratio)


@dataclass
class LeadFilter:
    """Per-axis constant-velocity Kalman filter over one frame's targets at a time (frames 1 apart).

    The axes share one covariance (same model and noises), so the state is (position, velocity) per axis and
    one 2x2 covariance. Lead 0 is compensation off: the filtered position itself. A large `noise_ratio` (1e6)
    follows each target as it comes.
    """

    lead: float
    noise_ratio: float = LIVE_NOISE_RATIO
    _state: np.ndarray | None = field(default=None, init=False, repr=False)  # (2, D): position, velocity
    _cov: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)), init=False, repr=False)

    def __post_init__(self) -> None:
        check_lead(self.lead)
        check_noise_ratio(self.noise_ratio)
        q = self.noise_ratio  # white acceleration over one frame, in units of the measurement variance
        self._transition = np.array([[1.0, 1.0], [0.0, 1.0]])
        self._process = q * np.array([[1 / 3, 1 / 2], [1 / 2, 1.0]])

    def reset(self) -> None:
        self._state = None

    def update(self, target: np.ndarray) -> np.ndarray:
        """Take this frame's target (D,), return the command: where the filtered path is `lead` frames on."""
        target = np.asarray(target, dtype=np.float64)
        if self._state is None:
            self._state = np.stack([target, np.zeros_like(target)])
            self._cov = np.diag([1.0, _INITIAL_VELOCITY_VARIANCE])
        else:
            state = self._transition @ self._state
            cov = self._transition @ self._cov @ self._transition.T + self._process
            gain = cov[:, 0] / (cov[0, 0] + 1.0)  # measurement variance 1, the unit of noise_ratio
            self._state = state + np.outer(gain, target - state[0])
            self._cov = cov - np.outer(gain, cov[0])
        return self._state[0] + self.lead * self._state[1]


def filter_path(path: np.ndarray, lead: float, noise_ratio: float = LIVE_NOISE_RATIO) -> np.ndarray:
    """The commands the live env gives robot B for predicted `path` (T, D), one frame at a time."""
    live = LeadFilter(lead, noise_ratio)
    return np.stack([live.update(point) for point in np.asarray(path, dtype=np.float64)])
