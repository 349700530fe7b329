"""`make demo`'s wall time: a git ref's `rtcn demo` against the working tree's, same machine, one run.

    python benchmarks/demo_speed.py [--ref REF]

Each runs `rtcn demo` with its own defaults (what `make demo` runs at that commit) into a temporary folder,
timed from process start to exit: the ref first (checked out with `git worktree`, same venv), then this tree.
The table goes into docs/RESULTS.md with what each demo collected and evaluated, read from its outputs.
"""

import argparse
import json
import os
import tempfile
from pathlib import Path

from git_ref import REPO, checkout, timed_rtcn
from results import markdown_table, write_section

TITLE = "Demo speed: previous code vs this tree"


def what_it_ran(out: Path) -> list[str]:
    """Episodes collected, pairs the demo's evals replayed, and the shipped policy's imitation and floor means
    (cm), from the files the demo wrote."""
    info = json.loads((out / "dataset" / "meta" / "info.json").read_text())
    shipped = json.loads((out / "eval_pretrained" / "metrics.json").read_text())
    smoke = out / "eval" / "metrics.json"  # demos before 2026-12-17 also evaluated the smoke-trained policy
    smoke_pairs = len(json.loads(smoke.read_text())["pairs"]) if smoke.is_file() else 0
    overall = shipped["aggregate"]["overall"]
    return [
        f"{info['total_episodes']} x {info['total_frames'] // info['total_episodes']} frames",
        f"{len(shipped['pairs'])} + {smoke_pairs}",
        f"{overall['imitation_cm']['mean']:.2f}",
        f"{overall['floor_cm']['mean']:.2f}",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ref", default="HEAD", help="the git ref of the previous code")
    parser.add_argument("--title", default=TITLE, help="the docs/RESULTS.md section it writes")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="rtcn_demo_speed_") as tmp, checkout(args.ref) as (old_code, commit):
        old_out, new_out = Path(tmp) / "old", Path(tmp) / "new"
        old_s = timed_rtcn(old_code, ["demo", "--out", str(old_out)])
        new_s = timed_rtcn(REPO, ["demo", "--out", str(new_out)])
        rows = [
            [f"`{args.ref}` ({commit})", f"{old_s / 60:.1f}", "1.00", *what_it_ran(old_out)],
            ["this tree", f"{new_s / 60:.1f}", f"{new_s / old_s:.2f}", *what_it_ran(new_out)],
        ]
    body = (
        f"`rtcn demo` with each commit's defaults (what `make demo` runs), timed from process start to exit on "
        f"this machine ({os.cpu_count()} cores), one after the other. Goal: at most a third of the ref's time.\n\n"
        + markdown_table(
            [
                "code",
                "wall time (min)",
                "time / ref's",
                "episodes collected",
                "eval pairs (shipped + smoke)",
                "shipped policy: imitation mean (cm)",
                "floor mean (cm)",
            ],
            rows,
        )
        + "\n\nEach demo's own shipped policy and defaults; imitation and floor are its `eval_pretrained` numbers."
    )
    write_section(args.title, body)
    print(body)


if __name__ == "__main__":
    main()
