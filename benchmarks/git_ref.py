"""A git ref of this repository checked out beside the working tree, for ref-vs-tree timings in one run.

Benchmark code: the ref runs from the same venv with PYTHONPATH pointing at its checkout.
"""

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


@contextmanager
def checkout(ref: str) -> Iterator[tuple[Path, str]]:
    """(folder, short commit) of `ref` in a temporary `git worktree`, removed on exit."""
    with tempfile.TemporaryDirectory(prefix="rtcn_ref_") as tmp:
        code = Path(tmp) / "ref"
        subprocess.run(["git", "worktree", "add", "--detach", str(code), ref], cwd=REPO, check=True)
        try:
            commit = subprocess.run(
                ["git", "rev-parse", "--short", ref], cwd=REPO, check=True, capture_output=True, text=True
            ).stdout.strip()
            yield code, commit
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(code)], cwd=REPO, check=True)


def timed_rtcn(code: Path, args: list[str], exit_status: int = 0) -> float:
    """Wall seconds of one `rtcn ARGS` from the code at `code`, process start to exit; it must exit with
    `exit_status` (2: a bad-input run, its one line left on stderr)."""
    env = os.environ | {"PYTHONPATH": str(code), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    start = time.perf_counter()
    run = subprocess.run(
        [sys.executable, "-m", "rtcn.cli.main", *args],
        cwd=code,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL if exit_status else None,
    )
    seconds = time.perf_counter() - start
    if run.returncode != exit_status:
        raise RuntimeError(f"rtcn {' '.join(args)} at {code} exited {run.returncode}, not {exit_status}")
    return seconds
