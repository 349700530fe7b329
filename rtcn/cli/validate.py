"""`rtcn validate`: check a dataset end to end (rtcn.data.validate) and exit non-zero on a problem."""

import argparse

from rtcn.cli.flags import add_command, add_dataset_flags
from rtcn.errors import RtcnError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "validate",
        help="check a dataset end to end: metadata against files, every video, features, values",
        description="Check a LeRobot v3 dataset written by `rtcn collect`: metadata against the files, every "
        "episode's video frames (count and size), the documented features, one robot per episode, no NaN or Inf, "
        "actions inside the workspace box. Prints a short report; exits 2 on a problem.",
    )
    add_dataset_flags(p)
    p.add_argument("--no-video", action="store_true", help="skip decoding the videos (metadata and data only)")
    p.set_defaults(func=handle_validate)


def handle_validate(args: argparse.Namespace) -> None:
    from rtcn.data.locate import locate_dataset
    from rtcn.data.validate import validate_dataset

    _, root = locate_dataset(args.root, args.repo_id, readable=False)  # the report names every problem
    report = validate_dataset(root, decode_videos=not args.no_video)
    print("\n".join(report.lines()))
    if not report.ok:
        raise RtcnError(f"{len(report.problems)} problem(s) in {root}; first: {report.problems[0]}")
