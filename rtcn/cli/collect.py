"""`rtcn collect`: flags (from CollectConfig's fields) -> CollectConfig -> the collector.

Like every command module, it imports only light modules at the top (flags, configs, choices); the command's
libraries load in its handler, so `--help` and a bad flag answer at once."""

import argparse
from pathlib import Path

from rtcn.arm_spec import load_arm_spec
from rtcn.cli.flags import add_command, add_config_flags, config_from_args
from rtcn.configs.collect import CollectConfig
from rtcn.robots import ROBOTS
from rtcn.sim.cameras import CAMERAS
from rtcn.sim.settings import MESH_DETAILS, PARTS, ROBOT_APPEARANCES
from rtcn.workers import AUTO_WORKERS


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
            "robots": f"arms to record, of {', '.join(ROBOTS)} (Arx5 and VX300S: robosuite-models' arms), or "
            "the name of an --arm-spec",
            "episodes": "episodes per robot",
            "frames": "frames (control steps) per episode",
            "root": "new, empty folder for the dataset",
            "repo_id": "USER/NAME the dataset is created (and later pushed) under",
            "cameras": f"views: {', '.join(CAMERAS)}",
            "image_size": "square image side in pixels",
            "randomize": "domain randomization schedule: every-frame, every:N or none",
            "randomize_parts": f"what each randomization redraws: {', '.join(PARTS)} (colours-per-camera: "
            "every camera its own colour draw, instead of colours; textures: procedural textures on the scene's "
            "surfaces and random material properties)",
            "robot_appearance": f"how the arm looks: {', '.join(ROBOT_APPEARANCES)} (silhouette: its segmentation "
            "mask in one flat colour, hiding which arm it is)",
            "mesh_detail": f"how finely the arms are drawn: {', '.join(MESH_DETAILS)} (simplified: each visual mesh "
            "reduced to a fifth of its triangles, for cheaper renders (docs/RESULTS.md); full: robosuite's own meshes; the "
            "physics is the same)",
            "grippers": "each arm with its own gripper (own), or every episode with one drawn from all six arms' own "
            "grippers (mixed)",
            "embodiment": "each arm as robosuite builds it (own); every episode's arm with each link rescaled by "
            "a factor drawn from 0.75-1.3, meshes included (scaled); every episode a new arm generated from random "
            "kinematic parameters, 5-7 joints, on a random pedestal with a random gripper, its frames naming robot "
            "Generated (random; --robots then only seed and order the episodes); or each episode one of those, a "
            "third each, one of each in every three episodes of an arm (mix). Scales and designs are recorded per episode in meta/rtcn_collection.json",
            "camera_rig": "where the cameras stand: the named ones of --cameras (named), or every episode "
            "--cameras-per-episode cameras of its own on a shell around the workspace, 0.9-1.5 m away, azimuth "
            "-110..110 deg, 5-50 deg up, field of view 40-60 deg, named rig0, rig1, ... (random; each frame's camera "
            "is recorded as with named ones)",
            "cameras_per_episode": "with --camera-rig random: cameras per episode",
            "vcodec": "video codec of the cameras: libsvtav1 (LeRobot's default AV1), h264 or hevc",
            "seed": "collection seed (same seed, same dataset)",
            "workers": "parallel collection processes; unset: one per CPU core, at most "
            f"{AUTO_WORKERS} (the episodes are the same for any count)",
            "fps": "control frequency = dataset fps",
            "shard": "collect only part SHARD (0-based) of --num-shards disjoint parts of the plan",
            "num_shards": "split the plan into this many parts (one per machine or array task); join with rtcn merge",
        },
        robots={"metavar": "ROBOT"},
        cameras={"metavar": "CAM"},
        randomize_parts={"metavar": "PART"},
    )
    p.add_argument(
        "--arm-spec",
        type=Path,
        nargs="+",
        default=[],
        metavar="FILE",
        help="an arm rtcn does not list, as a JSON spec (docs/collection.md, 'Bring your own arm'): name it in "
        "--robots too; the spec is recorded with the dataset, so later commands need no --arm-spec",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted collection at --root (same arguments; --workers may differ)",
    )
    p.set_defaults(func=handle_collect)

    m = add_command(
        subparsers,
        "merge",
        help="join datasets (the shards of one collection) into one with LeRobot's aggregate_datasets",
        description="Join the --shard datasets of one `rtcn collect` plan, in shard order, into a new dataset equal "
        "to a one-machine collection; other LeRobot datasets with the same features are joined in the given order.",
    )
    m.add_argument("--roots", type=Path, nargs="+", required=True, metavar="DIR", help="datasets to join")
    m.add_argument("--out", type=Path, required=True, metavar="DIR", help="new, empty folder for the result")
    m.add_argument("--repo-id", default=None, metavar="USER/NAME", help="repo id of the result (unset: the shards')")
    m.set_defaults(func=handle_merge)


def handle_collect(args: argparse.Namespace) -> None:
    config = config_from_args(CollectConfig, args, arm_specs=[load_arm_spec(f).to_record() for f in args.arm_spec])
    config.validate(args.resume)  # a bad flag is one line before the simulator and LeRobot load
    from rtcn.collect.run import collect_dataset

    root = collect_dataset(config, resume=args.resume, verbose=args.verbose)
    print(
        f"dataset written to {root} ({len(config.robots)} robots x {config.episodes} episodes x {config.frames} frames)"
    )


def handle_merge(args: argparse.Namespace) -> None:
    from rtcn.data.merge import merge_datasets

    report = merge_datasets(args.roots, args.out, repo_id=args.repo_id, verbose=args.verbose, show_progress=True)
    print("\n".join(report.lines()))
