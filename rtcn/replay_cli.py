"""`rtcn replay`: replay a recorded episode's end-effector path on any arm and print the tracking error."""

import argparse
import json
from pathlib import Path

from rtcn.cli import add_command
from rtcn.replay import REPLAY_SOURCES, replay_episode
from rtcn.robots import ROBOTS


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "replay",
        help="replay an episode's world-frame end-effector path on another (or the same) arm",
        description="Replay episode K's recorded end-effector trajectory on TARGET with absolute world-frame control, "
        "write a video (recorded views above, replay below) and print the tracking error as JSON.",
    )
    p.add_argument("--root", type=Path, help="dataset folder (from rtcn collect)")
    p.add_argument("--repo-id", help="dataset repo id; with no --root it is loaded through LeRobot's cache")
    p.add_argument("--episode", type=int, required=True, help="episode index in the dataset")
    p.add_argument("--robot", required=True, help=f"arm that replays: {', '.join(ROBOTS)}")
    p.add_argument("--out", type=Path, default=Path("outputs/replay"), help="folder for the video and JSON")
    p.add_argument(
        "--source",
        default="pos",
        choices=REPLAY_SOURCES,
        help="pos: the achieved end-effector path; action: the commanded targets",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    summary = replay_episode(args.root, args.episode, args.robot, args.out, source=args.source, repo_id=args.repo_id)
    print(json.dumps(summary, indent=2))
