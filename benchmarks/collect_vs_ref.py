"""Collection speed against the previous code: a git ref's `rtcn collect` and the working tree's, with the same
arguments (otherwise the defaults), on this machine, in one run.

    python benchmarks/collect_vs_ref.py [--ref REF] [--robots ROBOT ...] [--episodes 1] [--frames 60] \\
        [--repeats 2] [--title TITLE]

The ref is checked out with `git worktree` and runs from the same venv (benchmarks/git_ref.py). The two
alternate `--repeats` times, each a whole `rtcn collect` timed from process start to exit (imports, the
worker processes, rendering, writing, joining and validating: what a user waits for). The table gives the
median frames per second of each and the tree's speed-up; the last column says whether the two datasets hold
the same end-effector paths, joint states and actions, number for number (only the pixels may differ).
Each repeat also times the same plan at 2 frames per episode: what a run costs whatever its length (imports,
worker start-up, simulator builds, the join and the validation), so that the table can give the speed-up of the
per-frame work (rendering, stepping, writing) apart from it.
"""

import argparse
import glob
import os
import statistics
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
from git_ref import REPO, checkout, timed_rtcn
from results import markdown_table, write_section

TITLE = "Collection speed: previous code vs this tree"
SAME = ("observation.eef_pos", "observation.state", "action")  # what a collection's physics writes


def frames_table(root: Path) -> pd.DataFrame:
    """Every frame of the dataset at `root`, in episode order."""
    return pd.concat([pd.read_parquet(f) for f in sorted(glob.glob(str(root / "data" / "*" / "*.parquet")))])


def same_paths(old: Path, new: Path) -> str:
    """'identical', or which of SAME differ between the two datasets."""
    a, b = frames_table(old), frames_table(new)
    differ = [c for c in SAME if len(a) != len(b) or not np.array_equal(np.stack(a[c]), np.stack(b[c]))]
    return "identical" if not differ else "differ: " + ", ".join(differ)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ref", default="HEAD", help="the git ref of the previous code")
    # The four arms every rtcn version knows, so an older --ref accepts the default too.
    parser.add_argument("--robots", nargs="+", default=["Panda", "Sawyer", "IIWA", "Jaco"])
    parser.add_argument("--episodes", type=int, default=1, help="per robot")
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=2, help="runs of each, alternating")
    parser.add_argument("--title", default=TITLE, help="the docs/RESULTS.md section it writes")
    args = parser.parse_args()
    frames = len(args.robots) * args.episodes * args.frames
    plan = ["--robots", *args.robots, "--episodes", str(args.episodes), "--frames", str(args.frames)]
    short = [*plan[:-1], "2"]  # the same plan at 2 frames per episode: what a run costs whatever its length
    speeds: dict[str, list[float]] = {"ref": [], "tree": []}
    fixed: dict[str, list[float]] = {"ref": [], "tree": []}  # seconds of the 2-frame plan
    with tempfile.TemporaryDirectory(prefix="rtcn_collect_ref_") as tmp, checkout(args.ref) as (old_code, commit):
        for i in range(args.repeats):
            for name, code in (("ref", old_code), ("tree", REPO)):
                root = Path(tmp) / f"{name}{i}"
                seconds = timed_rtcn(code, ["collect", *plan, "--root", str(root), "--repo-id", f"bench/{name}{i}"])
                short_root = Path(tmp) / f"{name}{i}_short"
                fixed[name].append(
                    timed_rtcn(code, ["collect", *short, "--root", str(short_root), "--repo-id", f"bench/{name}{i}s"])
                )
                speeds[name].append(frames / seconds)
                print(
                    f"{name} run {i}: {frames / seconds:.1f} frames/s, 2-frame plan {fixed[name][-1]:.0f} s", flush=True
                )
        same = same_paths(Path(tmp) / "ref0", Path(tmp) / "tree0")
    old, new = statistics.median(speeds["ref"]), statistics.median(speeds["tree"])
    fixed_old, fixed_new = statistics.median(fixed["ref"]), statistics.median(fixed["tree"])
    short_frames = len(args.robots) * args.episodes * 2
    # Seconds per frame beyond the 2-frame plan's cost: the per-frame work alone.
    per_frame_old = (frames / old - fixed_old) / (frames - short_frames)
    per_frame_new = (frames / new - fixed_new) / (frames - short_frames)
    rows = [
        [f"`{args.ref}` ({commit})", f"{old:.1f}", "1.00x", f"{fixed_old:.0f}", f"{per_frame_old * 1000:.0f}"]
        + ["1.00x", "(the ref)"],
        ["this tree", f"{new:.1f}", f"**{new / old:.2f}x**", f"{fixed_new:.0f}", f"{per_frame_new * 1000:.0f}"]
        + [f"{per_frame_old / per_frame_new:.2f}x", same],
    ]
    body = (
        f"`rtcn collect` of {', '.join(args.robots)} x {args.episodes} episode(s) x {args.frames} frames ({frames} "
        f"frames), every other setting at its default, {args.repeats} runs of each alternating, timed from start "
        f"to exit on this machine ({os.cpu_count()} cores); frames/s: the median over the runs. The last column "
        f"compares {', '.join(SAME)} of the two datasets' first runs. Per-run cost: the median seconds of the same "
        "plan at 2 frames per episode; per-frame work: the rest of a run's time over the rest of its frames.\n\n"
        + markdown_table(
            [
                "code",
                "frames/s",
                "speed-up",
                "per-run cost (s)",
                "per-frame work (ms)",
                "its speed-up",
                "paths vs the ref",
            ],
            rows,
        )
    )
    write_section(args.title, body)
    print(body)


if __name__ == "__main__":
    main()
