"""`rtcn replay`: replay a recorded episode's end-effector path on any arm, write a video and the tracking error."""

import argparse
import json
from pathlib import Path

import numpy as np

from rtcn.cli.flags import add_command, add_dataset_flags, add_lead_flag
from rtcn.errors import check_choice
from rtcn.metrics import error_stats_cm
from rtcn.robots import FIXED_ROBOTS, check_targets

REPLAY_SOURCES = ("pos", "action")


def replay_episode(
    root: Path | None,
    episode: int,
    robot: str,
    out: Path,
    source: str = "pos",
    repo_id: str | None = None,
    show_progress: bool = True,
    lead: float | None = None,
) -> dict:
    """Replay episode `episode`'s recorded path on `robot`, commanded `lead` frames ahead (None: the arm's
    measured controller lag for `pos`, 0 for `action`; 0: off); write a video of all cameras and the errors as
    JSON."""
    check_choice("replay source", source, REPLAY_SOURCES)
    from rtcn.data.episodes import load_episode
    from rtcn.sim.replay import replay_trajectory
    from rtcn.video import tile_views, write_mp4

    ep = load_episode(root, episode, repo_id=repo_id)
    check_targets([robot])  # after the dataset is located: an arm of its recorded specs is a robot too
    targets = ep.eef_pos if source == "pos" else ep.action[:, :3]
    if source == "action" and lead is None:
        # The commands already lead the recorded path by the source arm's own lag: replayed as they are, on
        # the recording arm they reproduce it exactly. The default lead is for being on a path at time t.
        lead = 0.0
    size = next(iter(ep.images.values())).shape[1]
    result = replay_trajectory(
        robot, targets, ep.action[:, 3], ep.cameras, size, fps=ep.fps, show_progress=show_progress, lead=lead
    )
    out = Path(out)
    stem = f"replay_ep{episode:03d}_{ep.robot}_on_{robot}"
    # Recorded views on top, the replay's below.
    recorded = tile_views([ep.images[c] for c in ep.cameras])
    replayed = tile_views([result.images[c] for c in ep.cameras])
    video = write_mp4(out / f"{stem}.mp4", np.concatenate([recorded, replayed], axis=1), ep.fps)
    summary = {
        "episode": episode,
        "source_robot": ep.robot,
        "target_robot": robot,
        "source": source,
        "lead_frames": result.lead,
        "frames": len(ep),
        # Against the source arm's recorded end-effector path whatever --source replayed: how close the
        # replay comes to what the source robot actually did (never against the led path B was commanded).
        "tracking_error_cm": error_stats_cm(result.achieved, ep.eef_pos),
        "tracking_reference": "recorded observation.eef_pos",
        "video": str(video),
    }
    (out / f"{stem}.json").write_text(json.dumps(summary, indent=2))
    return summary


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "replay",
        help="replay an episode's world-frame end-effector path on another (or the same) arm",
        description="Replay episode K's recorded end-effector trajectory on TARGET with absolute world-frame control, "
        "write a video (recorded views above, replay below) and print the tracking error as JSON.",
    )
    add_dataset_flags(p)
    p.add_argument("--episode", type=int, required=True, help="episode index in the dataset")
    p.add_argument(
        "--robot",
        required=True,
        help=f"arm that replays: {', '.join(FIXED_ROBOTS)}, or an arm of the dataset's --arm-spec",
    )
    p.add_argument("--out", type=Path, default=Path("outputs/replay"), help="folder for the video and JSON")
    p.add_argument(
        "--source",
        default="pos",
        choices=REPLAY_SOURCES,
        help="pos: the achieved end-effector path; action: the commanded targets",
    )
    add_lead_flag(p)
    p.set_defaults(func=handle_replay)


def handle_replay(args: argparse.Namespace) -> None:
    summary = replay_episode(
        args.root, args.episode, args.robot, args.out, source=args.source, repo_id=args.repo_id, lead=args.lead
    )
    print(json.dumps(summary, indent=2))
