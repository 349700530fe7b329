"""`rtcn --help`, every command's `--help` and the flag errors answer without loading torch, LeRobot, robosuite,
MuJoCo, PyAV or SciPy: the commands parse into light config modules and load their libraries in their handlers
(benchmarks/startup_speed.py times it). Asserted on a fresh interpreter's sys.modules, not on a clock."""

import argparse
import json
import subprocess
import sys

from rtcn.cli.main import build_parser
from rtcn.data import layout

HEAVY = ("torch", "lerobot", "robosuite", "robosuite_models", "mujoco", "av", "scipy")

# Each argv runs through `rtcn.cli.main.main` in this child; after each, the heavy packages loaded so far.
CHILD = """
import contextlib, io, json, sys
from rtcn.cli.main import main

out = []
for argv in json.loads(sys.argv[1]):
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exit:
            code = exit.code
    out.append({"code": code, "stderr": err.getvalue(), "loaded": [m for m in sys.argv[2:] if m in sys.modules]})
print(json.dumps(out))
"""


def commands() -> list[str]:
    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return list(sub.choices)


def run_fresh(argvs: list[list[str]]) -> list[dict]:
    """The argvs, in order, in one new interpreter: exit status, stderr and heavy packages loaded after each."""
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, json.dumps(argvs), *HEAVY], capture_output=True, text=True, check=True
    )
    return json.loads(proc.stdout)


def test_help_of_rtcn_and_of_every_command_loads_no_heavy_library():
    names = commands()
    assert {"collect", "eval", "train", "demo", "push"} <= set(names)
    argvs = [["--help"], *([name, "--help"] for name in names)]
    for argv, result in zip(argvs, run_fresh(argvs), strict=True):
        assert result["code"] == 0, (argv, result["stderr"])
        assert result["loaded"] == [], f"rtcn {' '.join(argv)} loaded {result['loaded']}"


# (argv, what its one line says); NEW and OUT stand for folders that do not exist.
FLAG_ERRORS = [
    (["collect", "--root", "NEW", "--repo-id", "me/ds", "--robots", "Panda", "UR5"], "unknown robot 'UR5'"),
    (["collect", "--root", "NEW", "--repo-id", "me/ds", "--cameras", "front", "birdseye"], "unknown camera"),
    (["collect", "--repo-id", "me/ds"], "the following arguments are required: --root"),
    (["collect", "--root", "NEW", "--repo-id", "me/ds", "--randomize-parts", "colors"], "randomization part"),
    (["compare", "--out", "OUT", "--policy", "a=CKPT", "--targets", "UR5"], "unknown robot 'UR5'"),
    (["eval", "--policy", "CKPT", "--out", "OUT", "--render", "some"], "unknown --render 'some'; valid: report, all"),
    (["train", "--root", "NEW", "--out", "OUT", "--steps", "0"], "--steps must be positive, got 0"),
    ([], "the following arguments are required: COMMAND"),
]


def test_a_flag_error_is_one_line_before_any_heavy_library(tmp_path):
    argvs = [[str(tmp_path / w) if w in ("NEW", "OUT") else w for w in argv] for argv, _ in FLAG_ERRORS]
    for argv, (_, message), result in zip(argvs, FLAG_ERRORS, run_fresh(argvs), strict=True):
        lines = result["stderr"].splitlines()
        assert result["code"] == 2 and len(lines) == 1 and message in lines[0], (argv, result["stderr"])
        assert result["loaded"] == [], f"rtcn {' '.join(argv)} loaded {result['loaded']}"
    assert not any(tmp_path.iterdir())  # nothing written


def test_the_layout_marker_is_lerobots():
    """rtcn.data.layout names LeRobot's info file itself (importing it from LeRobot loads torch)."""
    from lerobot.datasets.utils import INFO_PATH

    assert layout.INFO_PATH == INFO_PATH
