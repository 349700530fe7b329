"""Replay a world-frame end-effector trajectory on any of the six arms and measure how closely it tracks.

This is the seed paper's action replay; replaying robot A's *true* path on robot B is the floor that
learned imitation is measured against. The arm is commanded `lead` frames ahead on the path
(rtcn.sim.lead), by default its measured controller lag, so that it is on the path on time rather than
trailing it; lead 0 commands the path as it is.
"""

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from rtcn.sim.env import ArmSim
from rtcn.sim.lead import lead_path, resolve_lead
from rtcn.sim.randomization import DomainRandomizer
from rtcn.sim.settings import DEFAULT_KP, RandomizeSchedule
from rtcn.sim.trajectory import min_jerk

SETTLE_S = 1.0  # unrecorded move from the arm's home pose to the path's first point


@dataclass
class ReplayResult:
    robot: str
    achieved: np.ndarray  # (T, 3) achieved eef positions, world frame, metres
    lead: float  # frames ahead on the path the arm was commanded (0: the path as given)
    images: dict[str, np.ndarray]  # camera -> (T, H, W, 3) uint8


def settle(sim: ArmSim, target: np.ndarray, gripper: float, fps: int) -> None:
    """Unrecorded min-jerk move from where the arm is to `target`, so a replay starts on the path (rendering
    nothing on the way: a quarter of a 60-frame replay's renders were of this move)."""
    start = sim.frame().eef_pos.astype(np.float64)
    n = max(1, round(SETTLE_S * fps))
    with sim.cameras_off():
        for s in min_jerk(np.arange(1, n + 1) / n):
            sim.step(start + s * (np.asarray(target, dtype=np.float64) - start), gripper)


class SimPool:
    """One simulator per (robot, cameras, image size, fps, kp), reset between replays instead of rebuilt.

    Building a robosuite environment costs 1-4 s, as long as an unrendered 60-frame replay; an eval replays
    every target several times. A reset arm replays a path bit for bit as a new one does
    (tests/test_replay.py checks it), so the pool changes no number, only the time. With `cameras` (and
    their `image_size`) the pool's rendered simulators also serve the unrendered replays, with their cameras
    off (ArmSim.cameras_off: the same physics), instead of a second simulator per arm. `reflections` is
    ArmSim's, for every simulator the pool builds.
    """

    def __init__(self, cameras: list[str] | None = None, image_size: int = 0, reflections: bool = True) -> None:
        self._sims: dict[tuple, ArmSim] = {}
        self._cameras, self._image_size, self._reflections = list(cameras or []), image_size, reflections

    def __len__(self) -> int:
        return len(self._sims)

    @contextmanager
    def sim(self, robot: str, cameras: list[str], image_size: int, fps: int, kp: float) -> Iterator[ArmSim]:
        if not cameras and self._cameras:
            with self.sim(robot, self._cameras, self._image_size, fps, kp) as sim, sim.cameras_off():
                yield sim
            return
        key = (robot, tuple(cameras), image_size, fps, kp)
        if key in self._sims:
            # Unrendered: the reset's images are never read (the settle follows, unrendered too), and rendering
            # them was a tenth of an eval's renders.
            with self._sims[key].cameras_off():
                self._sims[key].reset()
        else:
            self._sims[key] = ArmSim(robot, list(cameras), image_size, fps, kp=kp, reflections=self._reflections)
        yield self._sims[key]

    def close(self) -> None:
        for sim in self._sims.values():
            sim.close()
        self._sims.clear()

    def __enter__(self) -> "SimPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@contextmanager
def _fresh_sim(robot: str, cameras: list[str], image_size: int, fps: int, kp: float) -> Iterator[ArmSim]:
    with ArmSim(robot, list(cameras), image_size, fps, kp=kp) as sim:
        yield sim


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
    lead: float | None = None,
    pool: SimPool | None = None,
) -> ReplayResult:
    """Drive `robot` along `targets` (T, 3) with absolute world-frame OSC, rendering `cameras`: at frame t
    it is commanded `targets` at t + `lead` frames (`rtcn.sim.lead.lead_path`; None: the arm's measured lead,
    0: `targets[t]` itself). The gripper is not led: its command is `gripper[t]`. With `pool`, on its (reset)
    simulator for these settings rather than a new one; a randomized replay changes the model's colours,
    lights and cameras, so it always gets a new simulator."""
    lead = resolve_lead(robot, fps, lead)
    targets = lead_path(targets, lead)
    gripper = np.full(len(targets), -1.0) if gripper is None else np.asarray(gripper, dtype=np.float64)
    schedule = RandomizeSchedule.parse(randomize)
    make = pool.sim if pool is not None and not schedule.every else _fresh_sim
    with make(robot, list(cameras), image_size, fps, kp) as sim:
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
    return ReplayResult(robot=robot, achieved=np.asarray(achieved, dtype=np.float64), lead=lead, images=images)
