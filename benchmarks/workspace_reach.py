"""Check that every arm reaches the shared workspace box gripper-down, and how tightly it tracks a smooth path.

    python benchmarks/workspace_reach.py [--frames 400] [--baseline-kp 500] [--robots ARM ...]

Static error: each of the box's 8 corners approached over 1.5 s, then held 1.5 s. Tracking error: a random
min-jerk path through the box (rtcn's collector motion), at rtcn's kp and at a baseline kp, in the same run, and
at rtcn's kp once more commanded each arm's controller lead ahead (rtcn.sim.lead, as replays are by default).
Every arm of rtcn.robots.ROBOTS, or those of --robots (written as a section of their own).
"""

import argparse
import itertools

import numpy as np
from results import arms_title, markdown_table, write_section

from rtcn.metrics import error_stats_cm
from rtcn.robots import FIXED_ROBOTS, WORKSPACE, check_robots
from rtcn.sim.env import ArmSim
from rtcn.sim.lead import controller_lead, lead_path
from rtcn.sim.settings import DEFAULT_KP
from rtcn.sim.trajectory import min_jerk, random_path


def corner_errors_cm(sim: ArmSim, fps: int) -> list[float]:
    errors = []
    for corner in itertools.product(*zip(WORKSPACE.low, WORKSPACE.high, strict=True)):
        corner = np.asarray(corner)
        home = sim.reset().eef_pos.astype(np.float64)
        n = round(1.5 * fps)
        for s in np.concatenate([min_jerk(np.arange(1, n + 1) / n), np.ones(n)]):
            frame = sim.step(home + s * (corner - home), -1.0)
        errors.append(float(np.linalg.norm(frame.eef_pos - corner) * 100))
    return errors


def path_error_cm(sim: ArmSim, frames: int, fps: int, seed: int, lead: float = 0.0) -> dict[str, float]:
    """Tracking error of a random path, the arm commanded `lead` frames ahead on it (0: as drawn)."""
    start = sim.reset().eef_pos
    targets, gripper = random_path(start, frames, fps, WORKSPACE, np.random.default_rng(seed))
    commanded = lead_path(targets, lead)
    achieved = np.array([sim.step(commanded[t], gripper[t]).eef_pos for t in range(frames)])
    return error_stats_cm(achieved, targets)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=400)
    parser.add_argument("--baseline-kp", type=float, default=500.0)
    parser.add_argument("--fps", type=int, default=20)
    parser.add_argument("--robots", nargs="+", default=list(FIXED_ROBOTS), help="arms to measure (default: all)")
    args = parser.parse_args()
    robots = check_robots(args.robots)
    rows = []
    for robot in robots:
        row = [robot]
        with ArmSim(robot, [], 64, args.fps, kp=DEFAULT_KP, render=False) as sim:
            corners = corner_errors_cm(sim, args.fps)
            ours = path_error_cm(sim, args.frames, args.fps, seed=1)
            lead = controller_lead(robot, args.fps)
            compensated = path_error_cm(sim, args.frames, args.fps, seed=1, lead=lead)
        with ArmSim(robot, [], 64, args.fps, kp=args.baseline_kp, render=False) as sim:
            base = path_error_cm(sim, args.frames, args.fps, seed=1)
        row += [f"{max(corners):.2f}", f"{ours['mean']:.2f}", f"{ours['p95']:.2f}", f"{base['mean']:.2f}"]
        row += [f"{base['mean'] / ours['mean']:.1f}x", f"{lead:.2f}", f"{compensated['mean']:.2f}"]
        row += [f"{compensated['p95']:.2f}"]
        rows.append(row)
        print(row, flush=True)
    header = [
        "robot",
        "worst corner static error (cm)",
        f"path mean (cm), kp {DEFAULT_KP:g}",
        f"path p95 (cm), kp {DEFAULT_KP:g}",
        f"path mean (cm), kp {args.baseline_kp:g}",
        "improvement",
        "lead (frames)",
        f"path mean (cm), kp {DEFAULT_KP:g}, at the lead",
        f"path p95 (cm), kp {DEFAULT_KP:g}, at the lead",
    ]
    body = (
        f"Workspace box (world frame, m): low {WORKSPACE.low}, high {WORKSPACE.high}; absolute world-frame OSC_POSE, "
        f"orientation held gripper-down, {args.frames}-frame random min-jerk path at {args.fps} Hz.\n\n"
        + markdown_table(header, rows)
    )
    arms = "" if robots == list(FIXED_ROBOTS) else f" --robots {' '.join(robots)}"
    write_section(
        arms_title("Workspace reach and tracking", robots),
        body,
        command=f"python benchmarks/workspace_reach.py --frames {args.frames} --baseline-kp {args.baseline_kp:g}{arms}",
    )
    print(body)


if __name__ == "__main__":
    main()
