"""Evaluate several tcn checkpoints on one dataset with `rtcn eval`'s library code, and compare them.

Each `--policy NAME=CKPT` is evaluated on the episodes it did not train on, or on `--episodes` (every
source robot, every target robot); each `--loo ROBOT=NAME=CKPT` (a checkpoint trained without ROBOT) is
evaluated with ROBOT as the only source, on the same episodes. Every run writes its own OUT/<run>/ (metrics.json, report.md, figures); the
comparison table goes to OUT/comparison.md and, with --results-title, into docs/RESULTS.md.

    python recipes/eval_cross_robot.py --root data/bench --out outputs/bench_eval \
        --policy tcn=runs/tcn/checkpoints/last --policy supervised=runs/sup/checkpoints/last \
        --loo Jaco=tcn=runs/tcn_no_jaco/checkpoints/last --results-title "Benchmark: cross-robot imitation"
"""

import argparse
import time
from pathlib import Path

from rtcn.eval.compare import comparison_table
from rtcn.eval.cross_robot import CrossRobotEvalConfig, run_eval
from rtcn.results import write_section


def _split(spec: str, parts: int, flag: str) -> list[str]:
    fields = spec.split("=", parts - 1)
    if len(fields) != parts or not all(fields):
        raise SystemExit(f"{flag} {spec!r}: expected {'='.join(['X'] * parts)}")
    return fields


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", type=Path, required=True, help="dataset written by rtcn collect")
    parser.add_argument("--out", type=Path, required=True, help="one subfolder per eval run, plus comparison.md")
    parser.add_argument("--policy", action="append", default=[], help="NAME=CHECKPOINT, evaluated on held-out episodes")
    parser.add_argument("--loo", action="append", default=[], help="ROBOT=NAME=CHECKPOINT trained without ROBOT")
    parser.add_argument(
        "--episodes",
        type=int,
        nargs="+",
        default=None,
        help="source episodes for every run (default: each one's held-out)",
    )
    parser.add_argument("--device", default="cpu", help="torch device for the policies")
    parser.add_argument("--results-title", default=None, help="also write the table under this docs/RESULTS.md heading")
    args = parser.parse_args()

    plans = [(name, Path(ckpt), None) for name, ckpt in (_split(s, 2, "--policy") for s in args.policy)]
    plans += [(name, Path(ckpt), robot) for robot, name, ckpt in (_split(s, 3, "--loo") for s in args.loo)]
    runs, lines = {}, []
    for name, ckpt, holdout in plans:
        label = name if holdout is None else f"{name}, leave {holdout} out"
        run_dir = args.out / (name if holdout is None else f"{name}_loo_{holdout}")
        start = time.monotonic()
        cfg = CrossRobotEvalConfig(
            policy=ckpt, root=args.root, out=run_dir, episodes=args.episodes, holdout_robot=holdout, device=args.device
        )
        runs[label] = run_eval(cfg)
        lines.append(f"- {label}: `{run_dir}/report.md` ({time.monotonic() - start:.0f} s)")
    table = comparison_table(runs)
    body = f"{table}\n\n" + "\n".join(lines)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "comparison.md").write_text(body + "\n")
    print(body)
    if args.results_title:
        print(f"wrote {write_section(args.results_title, body)}")


if __name__ == "__main__":
    main()
