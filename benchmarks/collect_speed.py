"""Frames/s of `rtcn collect` against the bare floor (same sim stepping + rendering, no dataset writing).

    python benchmarks/collect_speed.py [--frames 60] [--episodes 1] [--image-size 128]

Both are measured in the same run, with 1 and 2 workers, and the table goes to docs/RESULTS.md.
Render settings of the floor are rtcn's: no offscreen multisampling, no shadow maps (rtcn/sim/env.py).
"""

import argparse
import multiprocessing as mp
import shutil
import tempfile
import time
from pathlib import Path

from results import markdown_table, write_section

from rtcn.collect import CollectConfig, EpisodeJob, _split, collect_dataset, plan_jobs, record_episode
from rtcn.sim.env import ArmSim


def floor_jobs(args: tuple[CollectConfig, list[EpisodeJob]]) -> int:
    """Step and render the jobs exactly as the collector does, and throw the frames away."""
    config, jobs = args
    frames, sim = 0, None
    for job in jobs:
        if sim is None or sim.robot != job.robot:
            if sim is not None:
                sim.close()
            sim = ArmSim(job.robot, config.cameras, config.image_size, config.fps, kp=config.kp)
        frames += len(record_episode(sim, job, config)[0])
    if sim is not None:
        sim.close()
    return frames


def time_floor(config: CollectConfig) -> float:
    jobs = plan_jobs(config)
    start = time.perf_counter()
    if config.workers == 1:
        floor_jobs((config, jobs))
    else:
        with mp.get_context("spawn").Pool(config.workers) as pool:
            pool.map(floor_jobs, [(config, chunk) for chunk in _split(jobs, config.workers)])
    return time.perf_counter() - start


def time_collect(config: CollectConfig) -> float:
    start = time.perf_counter()
    collect_dataset(config, show_progress=False)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--episodes", type=int, default=1, help="per robot")
    parser.add_argument("--image-size", type=int, default=128)
    args = parser.parse_args()
    rows, results = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            root = Path(tmp) / f"w{workers}"
            config = CollectConfig(
                root=root,
                repo_id="bench/collect",
                episodes=args.episodes,
                frames=args.frames,
                image_size=args.image_size,
                workers=workers,
            )
            n = len(plan_jobs(config)) * args.frames
            floor_fps = n / time_floor(config)
            collect_fps = n / time_collect(config)
            shutil.rmtree(root, ignore_errors=True)
            results[workers] = (floor_fps, collect_fps)
            overhead = 1 - collect_fps / floor_fps
            rows.append([workers, n, f"{floor_fps:.1f}", f"{collect_fps:.1f}", f"{overhead:+.0%}"])
            print(rows[-1], flush=True)
    scaling = results[2][1] / results[1][1]
    body = (
        f"4 arms x {args.episodes} episode(s) x {args.frames} frames, 2 cameras (front, side) at {args.image_size} px, "
        "randomization every frame. Floor = the same robosuite stepping, randomization and rendering with no dataset "
        "writing; collect = `rtcn collect` (PNG frames + video encoding + parquet + finalize, and for 2 workers the "
        "merge).\n\n"
        + markdown_table(["workers", "frames", "floor frames/s", "collect frames/s", "writing overhead"], rows)
        + f"\n\n2 workers / 1 worker (collect): **{scaling:.2f}x**. Goals: overhead <= 10%, scaling >= 1.7x."
    )
    write_section(
        "Collection speed",
        body,
        command="python benchmarks/collect_speed.py "
        + " ".join(f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items()),
    )
    print(body)


if __name__ == "__main__":
    main()
