"""How long README's test command takes, and which tests take it: `make test`, timed, its slowest tests listed.

    python benchmarks/suite_time.py [--cwd DIR] [--slowest 12]

Runs `make install`, then `make test` in DIR (default: this checkout; a clean clone gives what CI sees), and
writes docs/RESULTS.md's section "Test suite time": the wall time of `make test` against the goal of at most
10 minutes, each pytest run's own summary, and the slowest tests from pytest's `--durations` report
(pyproject's addopts). An absolute time of one machine, not a ratio: compare it only with runs on the same one.
"""

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

from results import markdown_table, write_section

GOAL_MIN = 10.0  # issue 28: `make test` from a clean clone in at most 10 minutes
_DURATION = re.compile(r"^\s*(\d+\.\d+)s (call|setup|teardown)\s+(\S+)", re.M)
_SUMMARY = re.compile(r"^=*\s*(\d+ (?:passed|failed).*? in [\d.]+s.*?)\s*=*$", re.M)  # with -q or without


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cwd", type=Path, default=Path(__file__).resolve().parent.parent, help="checkout to test")
    parser.add_argument("--slowest", type=int, default=12, help="how many of the slowest tests to list")
    args = parser.parse_args()

    start = time.perf_counter()  # a clean clone installs first (.venv): timed apart from the tests
    install = subprocess.run(["make", "install"], cwd=args.cwd, capture_output=True, text=True)
    install_min = (time.perf_counter() - start) / 60
    if install.returncode != 0:
        raise SystemExit(f"make install failed (exit {install.returncode}): {install.stderr[-2000:]}")
    start = time.perf_counter()
    run = subprocess.run(["make", "test"], cwd=args.cwd, capture_output=True, text=True)
    minutes = (time.perf_counter() - start) / 60
    output = run.stdout + run.stderr
    sys.stdout.write(output[-3000:])
    if run.returncode != 0:
        raise SystemExit(f"make test failed (exit {run.returncode}); nothing written")

    durations = sorted(((float(s), phase, test) for s, phase, test in _DURATION.findall(output)), reverse=True)
    rows = [[test, phase, f"{seconds:.1f}"] for seconds, phase, test in durations[: args.slowest]]
    summaries = "; ".join(_SUMMARY.findall(output))
    verdict = "meets" if minutes <= GOAL_MIN else "misses"
    body = (
        f"`make test` in {args.cwd.name} on {os.cpu_count()} CPU cores: **{minutes:.1f} min** of wall time "
        f"(goal at most {GOAL_MIN:.0f} min: {verdict} it), after {install_min:.1f} min of `make install` "
        f"(nothing to do where .venv is installed). pytest's summaries: {summaries}.\n\n"
        f"The {len(rows)} slowest test phases (pytest `--durations`, seconds):\n\n"
        + markdown_table(["test", "phase", "s"], rows)
    )
    print(f"wrote {write_section('Test suite time', body)}")


if __name__ == "__main__":
    main()
