"""`rtcn collect`: parse flags into a CollectConfig and run the collector."""

import argparse
from pathlib import Path

from rtcn.cli import add_command
from rtcn.collect import CollectConfig, collect_dataset
from rtcn.robots import ROBOTS
from rtcn.sim.cameras import CAMERAS


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "collect",
        help="record random end-effector motions of the arms into a LeRobotDataset v3",
        description="Drive the arms along smooth random world-frame end-effector paths under domain randomization, "
        "render several synchronized cameras and write one LeRobotDataset v3 holding every robot.",
    )
    d = CollectConfig(root=Path("."), repo_id="x/y")
    p.add_argument(
        "--robots", nargs="+", default=list(ROBOTS), metavar="ROBOT", help=f"arms to record: {', '.join(ROBOTS)}"
    )
    p.add_argument("--episodes", type=int, default=d.episodes, help="episodes per robot")
    p.add_argument("--frames", type=int, default=d.frames, help="frames (control steps) per episode")
    p.add_argument("--root", type=Path, required=True, help="new, empty folder for the dataset")
    p.add_argument("--repo-id", required=True, help="USER/NAME the dataset is created (and later pushed) under")
    p.add_argument("--cameras", nargs="+", default=d.cameras, metavar="CAM", help=f"views: {', '.join(CAMERAS)}")
    p.add_argument("--image-size", type=int, default=d.image_size, help="square image side in pixels")
    p.add_argument(
        "--randomize", default=d.randomize, help="domain randomization schedule: every-frame, every:N or none"
    )
    p.add_argument("--seed", type=int, default=d.seed, help="collection seed (same seed, same dataset)")
    p.add_argument("--workers", type=int, default=d.workers, help="parallel collection processes")
    p.add_argument("--fps", type=int, default=d.fps, help="control frequency = dataset fps")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    config = CollectConfig(
        root=args.root,
        repo_id=args.repo_id,
        robots=args.robots,
        episodes=args.episodes,
        frames=args.frames,
        cameras=args.cameras,
        image_size=args.image_size,
        randomize=args.randomize,
        seed=args.seed,
        workers=args.workers,
        fps=args.fps,
    )
    root = collect_dataset(config)
    print(
        f"dataset written to {root} ({len(config.robots)} robots x {config.episodes} episodes x {config.frames} frames)"
    )
