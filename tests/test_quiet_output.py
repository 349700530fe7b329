"""What a new user's first screen shows: LeRobot's torchcodec fallback warning is one line, once."""

import logging

import rtcn

# The message LeRobot 0.6.1 logs (lerobot.utils.import_utils.get_safe_default_video_backend) when torchcodec
# is installed but its FFmpeg libraries are missing: the whole loading traceback, then the fallback.
LEROBOT_FALLBACK = (
    "Could not load libtorchcodec. Likely causes:\n  1. FFmpeg is not properly installed ...\n"
    "[start of libtorchcodec loading traceback]\n"
    + "Traceback line\n"
    * 40
    + "[end of libtorchcodec loading traceback].\n"
    "'torchcodec' is installed but cannot be loaded (see the error above). Falling back to 'pyav' as a default decoder."
)


def test_torchcodec_fallback_is_one_line_once(caplog):
    rtcn._torchcodec_once.shown = False
    logger = logging.getLogger("lerobot.utils.import_utils")
    with caplog.at_level(logging.WARNING, logger=logger.name):
        for _ in range(3):  # LeRobot checks once per dataset it opens
            logger.warning(LEROBOT_FALLBACK)
        logger.warning("another warning")
    messages = [r.getMessage() for r in caplog.records]
    assert messages == [
        "torchcodec cannot load here (no FFmpeg libraries it supports); video decodes with PyAV",
        "another warning",
    ]
