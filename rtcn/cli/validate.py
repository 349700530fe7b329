"""`rtcn validate`: check a dataset end to end (rtcn.data.validate) and exit non-zero on a problem."""

import argparse
from pathlib import Path

from rtcn.cli.flags import add_command, add_dataset_flags
from rtcn.errors import FindingsError, RtcnError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "validate",
        help="check a dataset end to end: metadata against files, every video, features, values",
        description="Check a LeRobot v3 dataset written by `rtcn collect`: metadata against the files, every "
        "episode's video frames (count and size), the documented features, one robot per episode, no NaN or Inf, "
        "actions inside the workspace box, the arm following its actions. Prints a short report; exits 1 when the only "
        "problems are episodes whose arm did not follow its path (one line each; drop them with lerobot-edit-dataset), "
        "2 on any other problem.",
    )
    add_dataset_flags(p)
    p.add_argument("--no-video", action="store_true", help="skip decoding the videos (metadata and data only)")
    p.set_defaults(func=handle_validate)


def handle_validate(args: argparse.Namespace) -> None:
    from rtcn.data.locate import locate_dataset
    from rtcn.data.validate import validate_dataset

    repo_id, root = locate_dataset(args.root, args.repo_id, readable=False)  # the report names every problem
    report = validate_dataset(root, decode_videos=not args.no_video)
    print("\n".join(report.lines()))
    if report.only_unfollowed:
        raise FindingsError(unfollowed_line(repo_id, root, report.unfollowed))
    if not report.ok:
        raise RtcnError(f"{len(report.problems)} problem(s) in {root}; first: {report.problems[0]}")


def unfollowed_line(repo_id: str, root: Path, episodes: list[int]) -> str:
    """What to do about episodes whose arm did not follow its path: LeRobot's own editor drops them."""
    listed = ",".join(map(str, episodes))
    return (
        f"{len(episodes)} episode(s) of {root} did not follow their paths (episodes {listed}); drop them with "
        f"`lerobot-edit-dataset --repo_id={repo_id} --root={root} --new_repo_id={repo_id}_checked "
        f"--new_root={root}_checked --operation.type=delete_episodes --operation.episode_indices=[{listed}]`, "
        f"then run `rtcn validate --root {root}_checked`"
    )
