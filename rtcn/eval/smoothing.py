"""Offline smoothing of a predicted end-effector path before robot B replays it.

The policy predicts each frame on its own, so its path jitters from frame to frame; a robot asked to follow
that jitter shakes. The eval sees the whole source video, so a zero-phase low-pass filter (forward and
backward Butterworth) smooths the path without delaying it.
"""

import numpy as np
from scipy.signal import butter, filtfilt

from rtcn.errors import RtcnError

ORDER = 2


def check_cutoff(fps: float, cutoff_hz: float) -> None:
    """A cutoff is 0 (off) or below the Nyquist frequency of `fps`; checked before any slow work starts."""
    if cutoff_hz != 0 and not 0 < cutoff_hz < fps / 2:
        raise RtcnError(f"smoothing cutoff must be 0 (off) or in (0, {fps / 2:g}) Hz at {fps:g} fps, got {cutoff_hz:g}")


def smooth_path(path: np.ndarray, fps: float, cutoff_hz: float) -> np.ndarray:
    """(T, 3) path sampled at `fps` -> the same path low-passed at `cutoff_hz` (0: returned unchanged)."""
    check_cutoff(fps, cutoff_hz)
    if cutoff_hz == 0:
        return path
    b, a = butter(ORDER, cutoff_hz / (fps / 2))
    pad = min(3 * max(len(a), len(b)), len(path) - 1)
    if pad < 1:
        return path
    return filtfilt(b, a, np.asarray(path, dtype=np.float64), axis=0, padlen=pad)
