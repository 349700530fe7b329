"""`rtcn compare`: evaluate several tcn checkpoints on one dataset with `rtcn eval`'s library call, and
write their comparison table.

Each `--policy NAME=CKPT` is evaluated on the episodes it did not train on, or on `--episodes` (every
source robot, every target robot); each `--loo ROBOT=NAME=CKPT` (a checkpoint trained without ROBOT) is
evaluated with ROBOT as the only source, on the same episodes. Every run writes its own OUT/<run>/
(metrics.json, report.md, figures); the table goes to OUT/comparison.md. The ground-truth-replay floors
do not depend on the policy: they are replayed once for all runs and kept in OUT/floor_cache.json, which a
rerun into the same OUT reuses.

    rtcn compare --root data/bench --out outputs/bench_eval \\
        --policy tcn=runs/tcn --policy supervised=runs/sup --loo Jaco=tcn=runs/tcn_no_jaco
"""

import argparse
import time
from pathlib import Path

from rtcn.cli.eval import WORKERS_HELP
from rtcn.cli.flags import OUT_HELP, add_command, add_dataset_flags, add_lead_flag
from rtcn.configs.eval import CrossRobotEvalConfig
from rtcn.data.layout import register_collection_arms
from rtcn.errors import RtcnError
from rtcn.robots import DEFAULT_ROBOTS, check_robots

COMPARISON_FILE = "comparison.md"


def _fields(spec: str, form: str, flag: str) -> list[str]:
    """`spec` split like `form` (e.g. NAME=CKPT); a missing or empty field names the form expected."""
    parts = form.count("=") + 1
    fields = spec.split("=", parts - 1)
    if len(fields) != parts or not all(fields):
        raise RtcnError(f"{flag} {spec!r}: expected {form}")
    return fields


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "compare",
        help="evaluate several checkpoints (and leave-one-robot-out ones) and tabulate them",
        description=__doc__.split("\n\n")[1],
    )
    add_dataset_flags(p)
    p.add_argument("--out", type=Path, required=True, help=f"{OUT_HELP}: one subfolder per run, plus {COMPARISON_FILE}")
    p.add_argument("--policy", action="append", default=[], metavar="NAME=CKPT", help="evaluated on held-out episodes")
    p.add_argument(
        "--loo", action="append", default=[], metavar="ROBOT=NAME=CKPT", help="a checkpoint trained without ROBOT"
    )
    p.add_argument(
        "--episodes",
        type=int,
        nargs="+",
        default=None,
        help="source episodes for every run (default: each one's held-out)",
    )
    p.add_argument(
        "--targets", nargs="+", default=list(DEFAULT_ROBOTS), metavar="ROBOT", help="target robots that imitate"
    )
    p.add_argument("--device", default="cpu", help="torch device for the policies")
    p.add_argument("--workers", type=int, default=None, metavar="N", help=f"every run's eval: {WORKERS_HELP}")
    add_lead_flag(p)
    p.set_defaults(func=handle_compare)


def handle_compare(args: argparse.Namespace) -> None:
    plans = [(name, ckpt, None) for name, ckpt in (_fields(s, "NAME=CKPT", "--policy") for s in args.policy)]
    plans += [(name, ckpt, robot) for robot, name, ckpt in (_fields(s, "ROBOT=NAME=CKPT", "--loo") for s in args.loo)]
    if not plans:
        raise RtcnError("nothing to compare: pass --policy NAME=CKPT and/or --loo ROBOT=NAME=CKPT")
    if args.root is not None:  # the arms of its recorded specs are robots too (a light read of its record)
        register_collection_arms(args.root)
    check_robots([*args.targets, *(robot for _, _, robot in plans if robot is not None)])  # before any slow run
    from rtcn.data.index import read_index
    from rtcn.eval.compare import comparison_table
    from rtcn.eval.cross_robot import run_eval
    from rtcn.eval.floor_cache import FLOOR_CACHE_FILE, FloorCache

    dataset = read_index(args.root, args.repo_id)  # opened once, for every run
    floors = FloorCache(args.out / FLOOR_CACHE_FILE)
    runs, lines = {}, []
    for name, ckpt, holdout in plans:
        label = name if holdout is None else f"{name}, leave {holdout} out"
        run_dir = args.out / (name if holdout is None else f"{name}_loo_{holdout}")
        start = time.monotonic()
        cfg = CrossRobotEvalConfig(
            policy=ckpt,
            root=args.root,
            repo_id=args.repo_id,
            out=run_dir,
            episodes=args.episodes,
            targets=list(args.targets),
            holdout_robot=holdout,
            lead=args.lead,
            device=args.device,
            workers=args.workers,
        )
        runs[label] = run_eval(cfg, floors, dataset)
        floors.save()  # after every run, so an interrupted compare keeps the floors it replayed
        lines.append(f"- {label}: `{run_dir}/report.md` ({time.monotonic() - start:.0f} s)")
    lines.append(
        f"- ground-truth-replay floors: {floors.replays} replayed, shared by every run "
        f"(`{args.out / FLOOR_CACHE_FILE}` holds {len(floors)})"
    )
    body = f"{comparison_table(runs)}\n\n" + "\n".join(lines)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / COMPARISON_FILE).write_text(body + "\n")
    print(body)
