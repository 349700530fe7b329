"""Start-up of `rtcn`: `--help`, command help and a flag error, a git ref's code against the working tree's, one run.

    python benchmarks/startup_speed.py [--ref REF] [--repeats N]

Each command is a new `python -m rtcn.cli.main` process, timed from start to exit; the ref (checked out with
`git worktree`, the same venv) and this tree take turns, `--repeats` times each, and the table gives the
median of each. Goal (issue 28): at most 1.0 s for `rtcn --help`, `rtcn collect --help` and a bad `--robots`,
which load no torch, LeRobot, robosuite or MuJoCo (tests/test_light_start.py checks that on sys.modules).
"""

import argparse
import os
import statistics
import tempfile
from pathlib import Path

from git_ref import REPO, checkout, timed_rtcn
from results import markdown_table, write_section

TITLE = "Start-up: previous code vs this tree"
GOAL_S = 1.0


def commands(new_root: Path) -> list[tuple[list[str], int]]:
    """(argv, exit status) of each timed command; NEW is a folder that does not exist."""
    bad_robot = ["collect", "--root", str(new_root), "--repo-id", "me/ds", "--robots", "Panda", "UR5"]
    helps = [["--help"], *([name, "--help"] for name in ("collect", "eval", "train", "replay"))]
    return [*((argv, 0) for argv in helps), (bad_robot, 2)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ref", default="HEAD", help="the git ref of the previous code")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each command per code")
    parser.add_argument("--title", default=TITLE, help="the docs/RESULTS.md section to write")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="rtcn_startup_") as tmp, checkout(args.ref) as (old_code, commit):
        runs = commands(Path(tmp) / "new")
        times = {(i, code): [] for i in range(len(runs)) for code in ("old", "new")}
        for _ in range(args.repeats):
            for i, (argv, status) in enumerate(runs):
                times[i, "old"].append(timed_rtcn(old_code, argv, status))
                times[i, "new"].append(timed_rtcn(REPO, argv, status))
    rows = []
    for i, (argv, _) in enumerate(runs):
        old, new = statistics.median(times[i, "old"]), statistics.median(times[i, "new"])
        shown = " ".join(["rtcn", *argv]).replace(tmp, "TMP")
        goal = "yes" if new <= GOAL_S else "no"
        rows.append([f"`{shown}`", f"{old:.2f}", f"{new:.2f}", f"{old / new:.1f}x", goal])
    body = (
        f"Each command a new process, timed from start to exit, median of {args.repeats} (the ref and this tree "
        f"take turns), on this machine ({os.cpu_count()} cores, load average {load:.1f} at the start). Goal: at "
        f"most {GOAL_S:.1f} s.\n\n"
        + markdown_table(
            ["command", f"`{args.ref}` ({commit}) (s)", "this tree (s)", "speed-up", f"<= {GOAL_S:.1f} s"], rows
        )
    )
    write_section(args.title, body)
    print(body)


if __name__ == "__main__":
    main()
