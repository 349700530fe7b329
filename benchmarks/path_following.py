"""How closely each arm follows the collector's paths, and how often the collector draws an episode again.

    python benchmarks/path_following.py [--robots ARM ...] [--embodiments own scaled ...] [--episodes 40]
        [--frames 60] [--seed 7] [--workers 2]

For every arm and embodiment, the episodes `rtcn collect --seed S --episodes N --frames F --embodiment E` plans
(the same seeds, paths and arms: link scales, generated designs), run unrendered with the check off: per episode the three
figures of rtcn.path_following (the largest distance to the commanded position after its first second, the
largest move in one frame, the largest distance outside the workspace box), their median and largest over the
episodes, and the share of first draws that break a bound. An episode whose first draw breaks one is drawn
again as the collector draws it (draw 1, 2, ...) until one is kept: the redraws column is what the collector
would do. The bounds (rtcn.path_following) are chosen from this table: well clear of every arm as robosuite
builds it. Physics only: the images do not change whether an arm followed.
"""

import argparse
import multiprocessing as mp
import os

import numpy as np
from results import markdown_table, write_section

from rtcn.collect.plan import EpisodeJob
from rtcn.collect.recorder import MAX_DRAWS, record_episode
from rtcn.configs.collect import EMBODIMENTS, CollectConfig
from rtcn.data.features import ACTION, EEF_POS
from rtcn.path_following import CHECKS, bounds, path_fault, path_figures
from rtcn.robots import DEFAULT_ROBOTS, check_robots
from rtcn.sim.env import ArmSim


def drive(config: CollectConfig, job: EpisodeJob, draw: int, sims: dict) -> tuple[np.ndarray, np.ndarray]:
    """(achieved, commanded) end-effector paths of one draw, unrendered, in a simulator of the draw's arm."""
    arm = job.arm(config, draw)
    key = (arm.robot, arm.gripper, None if arm.link_scales is None else tuple(arm.link_scales), arm.design)
    if key not in sims:
        for sim in sims.values():
            sim.close()
        sims.clear()
        sims[key] = ArmSim(
            arm.robot,
            [],
            32,
            config.fps,
            kp=config.kp,
            gripper=arm.gripper,
            link_scales=arm.link_scales,
            arm_design=arm.design,
        )
    rows, _ = record_episode(sims[key], job, config, draw, check=False)
    return np.stack([row[EEF_POS] for row in rows]), np.stack([row[ACTION][:3] for row in rows])


def measure(config: CollectConfig) -> dict:
    """Figures (cm) per episode of the one robot of `config`, the checks its first draws broke, its redraws."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    sims: dict = {}
    figures, broken, redraws = {check: [] for check in CHECKS}, [], 0
    for episode in range(config.episodes):
        job = EpisodeJob(config.robots[0], episode)
        achieved, targets = drive(config, job, 0, sims)
        for check, values in path_figures(achieved, targets, config.fps).items():
            figures[check].append(100 * float(values.max()))
        fault = path_fault(achieved, targets, config.fps)
        if fault is not None:
            broken.append(fault.check)
        draw = 0
        while fault is not None and draw + 1 < MAX_DRAWS:
            draw += 1
            fault = path_fault(*drive(config, job, draw, sims), config.fps)
        redraws += draw
    for sim in sims.values():
        sim.close()
    return {"robot": config.robots[0], "embodiment": config.embodiment, "figures": figures, "broken": broken} | {
        "redraws": redraws
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", nargs="+", default=list(DEFAULT_ROBOTS))
    parser.add_argument("--embodiments", nargs="+", default=["own", "scaled"], choices=EMBODIMENTS)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--fps", type=int, default=20)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--title", default="Followed paths: the collector's check and its redraws")
    args = parser.parse_args()
    robots = check_robots(args.robots)
    configs = [
        CollectConfig(
            root=".",
            repo_id="local/path_following",
            robots=[robot],
            episodes=args.episodes,
            frames=args.frames,
            fps=args.fps,
            seed=args.seed,
            embodiment=embodiment,
        )
        for embodiment in args.embodiments
        for robot in robots
    ]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        results = []
        for result in pool.imap(measure, configs):
            results.append(result)
            print(result["robot"], result["embodiment"], result["broken"], result["redraws"], flush=True)
    rows = []
    for r in results:
        f = r["figures"]
        by_check = ", ".join(f"{c} {r['broken'].count(c)}" for c in CHECKS if c in r["broken"]) or "-"
        rows.append(
            [
                r["robot"],
                r["embodiment"],
                f"{np.median(f['tracking']):.2f} / {max(f['tracking']):.1f}",
                f"{np.median(f['jump']):.2f} / {max(f['jump']):.1f}",
                f"{np.median(f['workspace']):.2f} / {max(f['workspace']):.1f}",
                f"{len(r['broken'])} of {args.episodes} ({100 * len(r['broken']) / args.episodes:.0f}%)",
                by_check,
                str(r["redraws"]),
            ]
        )
    limits = bounds(args.fps)
    header = [
        "robot",
        "embodiment",
        "tracking after 1 s, per-episode max: median / largest (cm)",
        "largest move in one frame: median / largest (cm)",
        "outside the box: median / largest (cm)",
        "first draws rejected",
        "by check",
        "redraws to keep every episode",
    ]
    body = (
        f"The episodes `rtcn collect --seed {args.seed} --episodes {args.episodes} --frames {args.frames} --fps "
        f"{args.fps}` plans for each arm and embodiment, unrendered (the images do not change the physics), with "
        "the collector's check off; per episode the largest of each figure of `rtcn.path_following`, then their "
        "median and largest over the episodes. Bounds: tracking "
        f"{100 * limits['tracking']:g} cm after the first second, a move of {100 * limits['jump']:g} cm in one "
        f"frame ({args.fps} fps), {100 * limits['workspace']:g} cm outside the workspace box stretched to hold the "
        "episode's first position (its home); the column gives that distance. An episode whose "
        "first draw breaks one is drawn again as the collector draws it until one is kept (last column).\n\n"
        + markdown_table(header, rows)
    )
    write_section(args.title, body)
    print(body)


if __name__ == "__main__":
    main()
