"""What a new user's first screen shows: LeRobot's torchcodec fallback warning is one line, once."""

import importlib
import importlib.util
import logging

from lerobot.utils.import_utils import get_safe_default_video_backend

import rtcn

# What torchcodec raises when its FFmpeg libraries are missing: the whole loading traceback in one message.
NO_FFMPEG = (
    "Could not load libtorchcodec. Likely causes:\n  1. FFmpeg is not properly installed ...\n"
    "[start of libtorchcodec loading traceback]\n"
    + "Traceback line\n" * 40
    + "[end of libtorchcodec loading traceback]."
)


def test_torchcodec_fallback_is_one_line_once(caplog, monkeypatch):
    """LeRobot's own backend check, run with torchcodec failing to load as it does where FFmpeg is missing
    (here torchcodec loads, so its import is made to fail the way it does there)."""
    real_import = importlib.import_module

    def import_without_ffmpeg(name, *args, **kwargs):
        if name == "torchcodec":
            raise RuntimeError(NO_FFMPEG)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", import_without_ffmpeg)
    monkeypatch.setattr(rtcn._torchcodec_once, "shown", False, raising=False)
    logger = logging.getLogger("lerobot.utils.import_utils")
    with caplog.at_level(logging.WARNING, logger=logger.name):
        for _ in range(3):  # LeRobot checks once per dataset it opens
            assert get_safe_default_video_backend() == "pyav"
        logger.warning("another warning")
    messages = [r.getMessage() for r in caplog.records]
    assert messages == [
        "torchcodec cannot load here (no FFmpeg libraries it supports); video decodes with PyAV",
        "another warning",
    ]


def test_torchcodec_not_installed_says_so(caplog, monkeypatch):
    """Where torchcodec is not installed at all, LeRobot's check says so and the one line gives that reason."""
    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a, **k: None if name == "torchcodec" else real_find_spec(name, *a, **k),
    )
    monkeypatch.setattr(rtcn._torchcodec_once, "shown", False, raising=False)
    with caplog.at_level(logging.WARNING, logger="lerobot.utils.import_utils"):
        assert get_safe_default_video_backend() == "pyav"
    assert [r.getMessage() for r in caplog.records] == [
        "torchcodec cannot load here (not installed); video decodes with PyAV"
    ]
