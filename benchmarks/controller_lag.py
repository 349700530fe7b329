"""Fit each arm's controller lag (the lead that compensates it) on random paths, and the tracking error it leaves.

    python benchmarks/controller_lag.py [--paths 5] [--frames 400] [--fps 20] [--robots ARM ...] [--arm-spec FILE ...]

For every arm in rtcn.robots.ROBOTS (or those of --robots, written as a section of their own), unrendered: replay `--paths` random min-jerk paths through the workspace
box (rtcn's collector motion, seeds 0..P-1) uncompensated, and fit the effective delay tau, the fractional
number of frames by which the achieved path best matches the commanded one shifted (least mean distance,
linear interpolation between frames). Then replay `--paths` other paths (seeds 1000..) at lead 0 and at
lead tau, and report the tracking error against the path itself. The fitted values go into
rtcn/sim/lead.py's CONTROLLER_LEAD_FRAMES by hand (the script prints the dict); the table into docs/RESULTS.md.
"""

import argparse
from pathlib import Path

import numpy as np
from results import arms_title, markdown_table, write_section
from scipy.optimize import minimize_scalar

from rtcn.arm_spec import load_arm_spec
from rtcn.metrics import error_stats_cm
from rtcn.robots import FIXED_ROBOTS, WORKSPACE, check_robots, register_arm
from rtcn.sim.lead import lead_path
from rtcn.sim.replay import replay_trajectory
from rtcn.sim.trajectory import random_path

MAX_LEAD = 4.0  # frames; the fit's bound (the trials: leads of 2-3 frames were already worse than 1)
EVAL_SEED = 1000  # the evaluation paths' seeds start here, clear of the fitting paths'


def paths(n: int, frames: int, fps: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """`n` random collector paths (targets, gripper), each from its own seed and a random start in the box
    (the replay's unrecorded settle moves there first, as in every replay)."""
    out = []
    for k in range(n):
        rng = np.random.default_rng(seed + k)
        out.append(random_path(rng.uniform(WORKSPACE.low, WORKSPACE.high), frames, fps, WORKSPACE, rng))
    return out


def achieved(robot: str, path: tuple[np.ndarray, np.ndarray], lead: float, fps: int) -> np.ndarray:
    """The arm's achieved end-effector path commanded with `path` sampled `lead` frames ahead, unrendered."""
    targets, gripper = path
    return replay_trajectory(robot, targets, gripper, [], fps=fps, lead=lead).achieved


def fit_delay(pairs: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """tau minimising the mean distance between achieved(t + tau) and commanded(t), over every (commanded,
    achieved) pair; the last ceil(MAX_LEAD) frames are left out, where the shifted path is held at its end."""
    tail = int(np.ceil(MAX_LEAD))

    def mean_distance(tau: float) -> float:
        return float(np.mean([np.linalg.norm(lead_path(a, tau)[:-tail] - c[:-tail], axis=1).mean() for c, a in pairs]))

    return float(minimize_scalar(mean_distance, bounds=(0.0, MAX_LEAD), method="bounded").x)


def pooled_stats(robot: str, tests: list[tuple[np.ndarray, np.ndarray]], lead: float, fps: int) -> dict[str, float]:
    """Tracking error (cm) against the paths themselves, frames pooled over the paths, at `lead`."""
    runs = [achieved(robot, path, lead, fps) for path in tests]
    return error_stats_cm(np.concatenate(runs), np.concatenate([targets for targets, _ in tests]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--paths", type=int, default=5, help="random paths to fit on, and as many to evaluate on")
    parser.add_argument("--frames", type=int, default=400)
    parser.add_argument("--fps", type=int, default=20)
    parser.add_argument("--robots", nargs="+", default=list(FIXED_ROBOTS), help="arms to measure (default: all)")
    parser.add_argument(
        "--arm-spec", type=Path, nargs="+", default=[], help="arms of these specs too (printed, not written to RESULTS)"
    )
    args = parser.parse_args()
    for spec in args.arm_spec:
        register_arm(load_arm_spec(spec))
    robots = check_robots(args.robots)
    fitting = paths(args.paths, args.frames, args.fps, seed=0)
    tests = paths(args.paths, args.frames, args.fps, seed=EVAL_SEED)
    rows, leads = [], {}
    for robot in robots:
        tau = fit_delay([(targets, achieved(robot, (targets, grip), 0.0, args.fps)) for targets, grip in fitting])
        leads[robot] = round(tau, 2)
        off = pooled_stats(robot, tests, 0.0, args.fps)
        on = pooled_stats(robot, tests, leads[robot], args.fps)
        rows.append([robot, f"{leads[robot]:.2f}", f"{1000 * leads[robot] / args.fps:.0f}"])
        rows[-1] += [f"{off['mean']:.2f}", f"{off['p95']:.2f}", f"{on['mean']:.2f}", f"{on['p95']:.2f}"]
        rows[-1] += [f"{off['mean'] / on['mean']:.1f}x"]
        print(rows[-1], flush=True)
    header = [
        "robot",
        "lead tau (frames)",
        "tau (ms)",
        "mean (cm), lead 0",
        "p95 (cm), lead 0",
        "mean (cm), lead tau",
        "p95 (cm), lead tau",
        "improvement",
    ]
    body = (
        f"tau: each arm's effective controller delay, fitted on {args.paths} random min-jerk paths of {args.frames} "
        f"frames at {args.fps} Hz through the workspace box (seeds 0-{args.paths - 1}; absolute world-frame "
        "OSC_POSE, kp 1500, unrendered). Tracking error: the arm commanded with the path as it is (lead 0) and "
        f"sampled tau frames ahead (linear interpolation, end held), measured against the path, on {args.paths} "
        f"other paths (seeds {EVAL_SEED}-{EVAL_SEED + args.paths - 1}), frames pooled. The leads are "
        "`rtcn.sim.lead.CONTROLLER_LEAD_FRAMES`.\n\n" + markdown_table(header, rows)
    )
    print(body)
    print(f"CONTROLLER_LEAD_FRAMES = {leads!r}")
    if args.arm_spec:  # a user's own arm: its lead goes into its spec (lead_frames), not into rtcn's docs
        return
    arms = "" if robots == list(FIXED_ROBOTS) else f" --robots {' '.join(robots)}"
    write_section(
        arms_title("Controller lag", robots),
        body,
        command=f"python benchmarks/controller_lag.py --paths {args.paths} --frames {args.frames} --fps {args.fps}{arms}",
    )


if __name__ == "__main__":
    main()
