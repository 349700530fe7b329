"""Replay a world-frame end-effector trajectory on any of the four arms and measure how closely it tracks.

This is the seed paper's action replay; replaying robot A's *true* path on robot B is the floor that
learned imitation is measured against.
"""

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from rtcn.episodes import load_episode
from rtcn.errors import check_choice
from rtcn.metrics import error_stats_cm
from rtcn.sim.env import DEFAULT_KP, ArmSim
from rtcn.sim.randomization import DomainRandomizer, RandomizeSchedule
from rtcn.sim.trajectory import min_jerk
from rtcn.video import tile_views, write_mp4

REPLAY_SOURCES = ("pos", "action")
SETTLE_S = 1.0  # unrecorded move from the arm's home pose to the path's first point


@dataclass
class ReplayResult:
    robot: str
    achieved: np.ndarray  # (T, 3) achieved eef positions, world frame, metres
    images: dict[str, np.ndarray]  # camera -> (T, H, W, 3) uint8


def settle(sim: ArmSim, target: np.ndarray, gripper: float, fps: int) -> None:
    """Unrecorded min-jerk move from where the arm is to `target`, so a replay starts on the path."""
    start = sim.frame().eef_pos.astype(np.float64)
    n = max(1, round(SETTLE_S * fps))
    for s in min_jerk(np.arange(1, n + 1) / n):
        sim.step(start + s * (np.asarray(target, dtype=np.float64) - start), gripper)


def replay_trajectory(
    robot: str,
    targets: np.ndarray,
    gripper: np.ndarray | None = None,
    cameras: list[str] | tuple[str, ...] = ("front", "side"),
    image_size: int = 128,
    seed: int = 0,
    randomize: str = "none",
    fps: int = 20,
    kp: float = DEFAULT_KP,
    show_progress: bool = False,
) -> ReplayResult:
    """Drive `robot` through `targets` (T, 3) with absolute world-frame OSC, rendering `cameras`."""
    targets = np.asarray(targets, dtype=np.float64)
    gripper = np.full(len(targets), -1.0) if gripper is None else np.asarray(gripper, dtype=np.float64)
    schedule = RandomizeSchedule.parse(randomize)
    with ArmSim(robot, list(cameras), image_size, fps, kp=kp) as sim:
        settle(sim, targets[0], gripper[0], fps)
        randomizer = DomainRandomizer(sim.sim, sim.cameras, seed) if schedule.every else None
        achieved, frames = [], {cam: [] for cam in cameras}
        for t in tqdm(range(len(targets)), desc=f"replay on {robot}", unit="frame", disable=not show_progress):
            if randomizer is not None and schedule.due(t):
                randomizer.randomize()
            frame = sim.step(targets[t], gripper[t])
            achieved.append(frame.eef_pos)
            for cam in cameras:
                frames[cam].append(frame.images[cam])
    images = {cam: np.stack(v) for cam, v in frames.items()} if cameras else {}
    return ReplayResult(robot=robot, achieved=np.asarray(achieved, dtype=np.float64), images=images)


def replay_episode(
    root: Path | None,
    episode: int,
    robot: str,
    out: Path,
    source: str = "pos",
    repo_id: str | None = None,
    show_progress: bool = True,
) -> dict:
    """Replay episode `episode`'s recorded path on `robot`; write a video of all cameras and the errors as JSON."""
    check_choice("replay source", source, REPLAY_SOURCES)
    ep = load_episode(root, episode, repo_id=repo_id)
    targets = ep.eef_pos if source == "pos" else ep.action[:, :3]
    size = next(iter(ep.images.values())).shape[1]
    result = replay_trajectory(
        robot, targets, ep.action[:, 3], ep.cameras, size, fps=ep.fps, show_progress=show_progress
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
        "frames": len(ep),
        "tracking_error_cm": error_stats_cm(result.achieved, ep.eef_pos),
        "video": str(video),
    }
    (out / f"{stem}.json").write_text(json.dumps(summary, indent=2))
    return summary
