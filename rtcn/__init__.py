"""rtcn: robot-to-robot imitation from video with Time-Contrastive Networks, inside LeRobot."""

import logging
import os

__version__ = "0.1.0"

# robosuite logs a page of warnings at import and per env (no private macro file, no robosuite_models,
# controller parts a single arm lacks); none applies to rtcn. Errors still show.
logging.getLogger("robosuite_logs").addFilter(lambda record: record.levelno >= logging.ERROR)


def quiet_libav() -> None:
    """LeRobot hands video logging back to libav's default printer, which prints encoder statistics per file.

    Called by rtcn.data.locate, which every rtcn module that opens or writes a LeRobot dataset imports (PyAV
    takes a quarter of a second to load: not here, where `rtcn --help` would pay for it)."""
    try:
        import av.logging
    except ImportError:
        return
    av.logging.set_libav_level(av.logging.ERROR)


def _torchcodec_once(record: logging.LogRecord) -> bool:
    """LeRobot logs torchcodec's whole loading traceback each time it picks PyAV instead: one line, once."""
    msg = str(record.msg)
    if "'torchcodec'" not in msg or "pyav" not in msg:
        return True
    if getattr(_torchcodec_once, "shown", False):
        return False
    _torchcodec_once.shown = True
    # LeRobot says either "is installed but cannot be loaded" (its FFmpeg libraries are missing) or "is not
    # available in your platform" (not installed).
    reason = "no FFmpeg libraries it supports" if "cannot be loaded" in msg else "not installed"
    record.msg, record.args = f"torchcodec cannot load here ({reason}); video decodes with PyAV", ()
    return True


logging.getLogger("lerobot.utils.import_utils").addFilter(_torchcodec_once)
# SVT-AV1 (LeRobot's default video encoder) prints a 20-line banner per video; 1 = errors only.
os.environ.setdefault("SVT_LOG", "1")
