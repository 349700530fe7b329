"""Cross-robot eval speed: a git ref's `rtcn eval` against the working tree's, same data, same machine, one run.

    python benchmarks/eval_speed.py --root DATASET --policy CKPT --episodes 0 1 [--ref REF] [--targets ROBOT ...] \
        [--workers default 1 2] [--render-all] [--title T]

The ref is checked out with `git worktree` into a temporary folder and its `rtcn eval` runs with PYTHONPATH
pointing there (the same venv); then the working tree's, with the same arguments, once per `--workers` value
(the ref runs in one process: older code has no such flag); `default` runs it without the flag, as a user
would, and the row names the count the tree chose. Each is timed from process start to exit. The table
gives pairs (episode x target) per minute of each, the speed-up over the ref, and whether every number its
metrics.json shares with the ref's is identical (paths and the config aside). The tree renders robot B for the
report's pairs only by default (`rtcn eval --render`); `--render-all` adds a run of the tree at the first
`--workers` value with `--render all`, and says whether its cm numbers are the default run's.
"""

import argparse
import json
import os
import re
import tempfile
from collections import Counter
from pathlib import Path

from git_ref import REPO, checkout, timed_rtcn
from results import markdown_table, write_section

from rtcn.eval.metrics_schema import without_imitation_alignment

TITLE = "Eval speed: previous code vs this tree"
DEFAULT = "default"  # a --workers value: the tree's own default (no flag)
IGNORED = {"config", "outputs", "dataset", "policy", "baseline_policy"}  # paths and settings, not measurements


def run_eval(code: Path, args: argparse.Namespace, out: Path, workers: str = DEFAULT, *flags: str) -> float:
    """Wall seconds of one `rtcn eval` from the code at `code` (process start to exit); `--workers` unless
    `DEFAULT`, then `flags`."""
    cmd = ["eval", "--policy", str(args.policy), "--root", str(args.root), "--out", str(out)]
    cmd += ["--episodes", *map(str, args.episodes), "--targets", *args.targets]
    return timed_rtcn(code, cmd + ([] if workers == DEFAULT else ["--workers", workers]) + list(flags))


def differences(old: object, new: object, where: str = "") -> list[str]:
    """Paths of the numbers that differ between two metrics.json trees (keys only one side has are skipped)."""
    if isinstance(old, dict) and isinstance(new, dict):
        keys = [k for k in old if k in new and not (where == "" and k in IGNORED)]
        return [d for k in keys for d in differences(old[k], new[k], f"{where}/{k}")]
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return [f"{where} (length {len(old)} vs {len(new)})"]
        return [d for i, (a, b) in enumerate(zip(old, new, strict=True)) for d in differences(a, b, f"{where}[{i}]")]
    return [] if old == new else [f"{where}: {old} vs {new}"]


def changed_fields(diffs: list[str]) -> str:
    """The differing numbers grouped by quantity: list indices, the pair and source keys and the statistic
    (mean, median, p95, max) dropped, most frequent first."""
    fields = Counter()
    for diff in diffs:
        path = re.sub(r"\[\d+\]", "[]", diff.split(":")[0].split(" (")[0])
        path = re.sub(r"/(by_pair|by_source)/[^/]+", r"/\1/*", path)
        fields[re.sub(r"/(mean|median|p95|max)$", "", path)] += 1
    return ", ".join(f"`{name}` ({n})" for name, n in fields.most_common()) or "none"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", type=Path, required=True, help="an rtcn dataset")
    parser.add_argument("--policy", type=Path, required=True, help="a tcn checkpoint (run folder or pretrained_model)")
    parser.add_argument("--episodes", type=int, nargs="+", required=True)
    # The four arms every rtcn version knows, so an older --ref accepts the default too.
    parser.add_argument("--targets", nargs="+", default=["Panda", "Sawyer", "IIWA", "Jaco"])
    parser.add_argument("--ref", default="HEAD", help="the git ref of the previous code")
    parser.add_argument(
        "--workers",
        nargs="+",
        default=[DEFAULT],
        help=f"this tree's `rtcn eval --workers`, a run each; `{DEFAULT}`: without the flag",
    )
    parser.add_argument(
        "--render-all", action="store_true", help="also time the tree with `--render all` (every pair rendered)"
    )
    parser.add_argument("--title", default=TITLE, help="the docs/RESULTS.md section to write")
    args = parser.parse_args()
    args.root, args.policy = args.root.resolve(), args.policy.resolve()
    pairs = len(args.episodes) * len(args.targets)
    with tempfile.TemporaryDirectory(prefix="rtcn_eval_speed_") as tmp, checkout(args.ref) as (old_code, commit):
        old_s = run_eval(old_code, args, Path(tmp) / "old")
        old = json.loads((Path(tmp) / "old" / "metrics.json").read_text())
        runs = {}  # workers (as the table names them) -> (wall seconds, metrics.json)
        for workers in args.workers:
            out = Path(tmp) / f"new_w{workers}"
            seconds = run_eval(REPO, args, out, workers)
            metrics = json.loads((out / "metrics.json").read_text())
            ran = metrics["config"]["workers"]
            runs[f"{DEFAULT} ({ran})" if workers == DEFAULT else workers] = seconds, metrics
        if args.render_all:
            out = Path(tmp) / "new_render_all"
            seconds = run_eval(REPO, args, out, args.workers[0], "--render", "all")
            every = seconds, json.loads((out / "metrics.json").read_text())
    differing = changed_fields(differences(old, next(iter(runs.values()))[1]))
    rows = [[f"`{args.ref}` ({commit})", "1", f"{old_s:.0f}", f"{pairs / old_s * 60:.2f}", "1.00x", "(the ref)"]]
    labelled = [("this tree", workers, run) for workers, run in runs.items()]
    if args.render_all:
        labelled.append(("this tree, `--render all`", next(iter(runs)), every))
    for code, workers, (seconds, new) in labelled:
        diffs = differences(old, new)
        same = "identical" if not diffs else f"{len(diffs)} differ: " + "; ".join(diffs[:3])
        rows.append([code, workers, f"{seconds:.0f}", f"{pairs / seconds * 60:.2f}", f"{old_s / seconds:.2f}x", same])
    # The tree's runs against its first one: any worker count must give the same numbers, any --render the same
    # cm numbers.
    (first, (_, base)), *others = runs.items()
    among = "".join(
        f"; at {w} workers, {len(differences(base, m)) or 'no'} numbers differ from the tree's run at {first}"
        for w, (_, m) in others
    )
    if args.render_all:
        cm_diffs = differences(without_imitation_alignment(base), without_imitation_alignment(every[1]))
        among += (
            f"; with `--render all` (robot B rendered for all {pairs} pairs, against "
            f"{len(base['rendered_pairs'])} by default), {len(cm_diffs) or 'no'} numbers differ from the tree's "
            f"run at {first} but for the source-vs-imitation alignments"
        )
    body = (
        f"`rtcn eval` of `{args.policy.name}` on {len(args.episodes)} episodes x {len(args.targets)} targets "
        f"({pairs} pairs), default settings but where `--workers` is given, timed from start to exit on this machine "
        f"({os.cpu_count()} cores). The last column compares every number of the run's metrics.json with the "
        f"ref's{among}.\n\n"
        + markdown_table(
            ["code", "workers", "wall time (s)", "pairs per minute", "speed-up", "numbers vs the ref"], rows
        )
        + f"\n\nThe numbers that differ from the ref's, by field (count): {differing}."
    )
    write_section(args.title, body)
    print(body)


if __name__ == "__main__":
    main()
