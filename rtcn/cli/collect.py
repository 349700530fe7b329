"""`rtcn collect`: flags (from CollectConfig's fields) -> CollectConfig -> the collector."""

import argparse

from rtcn.cli.flags import add_command, add_config_flags, config_from_args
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
    add_config_flags(
        p,
        CollectConfig,
        {
            "robots": f"arms to record: {', '.join(ROBOTS)}",
            "episodes": "episodes per robot",
            "frames": "frames (control steps) per episode",
            "root": "new, empty folder for the dataset",
            "repo_id": "USER/NAME the dataset is created (and later pushed) under",
            "cameras": f"views: {', '.join(CAMERAS)}",
            "image_size": "square image side in pixels",
            "randomize": "domain randomization schedule: every-frame, every:N or none",
            "seed": "collection seed (same seed, same dataset)",
            "workers": "parallel collection processes",
            "fps": "control frequency = dataset fps",
        },
        robots={"metavar": "ROBOT"},
        cameras={"metavar": "CAM"},
    )
    p.set_defaults(func=handle_collect)


def handle_collect(args: argparse.Namespace) -> None:
    config = config_from_args(CollectConfig, args)
    root = collect_dataset(config)
    print(
        f"dataset written to {root} ({len(config.robots)} robots x {config.episodes} episodes x {config.frames} frames)"
    )
