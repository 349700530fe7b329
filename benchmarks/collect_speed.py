"""Frames/s of `rtcn collect` against its floor: the same collector with the dataset writer switched off.

    python benchmarks/collect_speed.py [--robots ...] [--episodes 1] [--frames 60] [--image-size 128] \\
        [--workers 1 2] [--repeats 3] [--results docs/RESULTS.md]

Both are the collector's library call, `rtcn.collect.run.collect_dataset`, on the same plan, with the same
worker count, in this process:

- floor = `collect_dataset(config, write=False)`: the plan, the worker processes, one simulator per arm,
  domain randomization, stepping, rendering every camera and assembling each frame, then dropping it;
- collect = `collect_dataset(config)`: all of that plus the writing: LeRobot's dataset writer (streaming
  video encoding, parquet), joining the episode parts with `aggregate_datasets` and validating the result.

For each worker count the two alternate `--repeats` times, after one untimed two-frame floor run (this
process's first simulator pays robosuite's imports); the table gives the median and the min-max range of
frames/s. Writing overhead = 1 - collect / floor, from the medians. The section goes to `--results`
(docs/RESULTS.md by default, between its markers); point it elsewhere for a trial run.
"""

import argparse
import shutil
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from results import RESULTS_PATH, markdown_table, write_section

from rtcn.collect.run import collect_dataset
from rtcn.configs.collect import CollectConfig
from rtcn.robots import DEFAULT_ROBOTS

TITLE = "Collection speed"


def timed(config: CollectConfig, write: bool) -> float:
    """Seconds of one collection of `config`'s plan (the root is removed afterwards)."""
    start = time.perf_counter()
    collect_dataset(config, show_progress=False, write=write)
    seconds = time.perf_counter() - start
    shutil.rmtree(config.root, ignore_errors=True)
    return seconds


def spread(values: list[float]) -> str:
    """'median (min-max)' of frames/s."""
    return f"{statistics.median(values):.1f} ({min(values):.1f}-{max(values):.1f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", nargs="+", default=list(DEFAULT_ROBOTS))
    parser.add_argument("--episodes", type=int, default=1, help="per robot")
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--image-size", type=int, default=128)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker counts to measure")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each (floor, collect) per worker count")
    parser.add_argument("--results", type=Path, default=RESULTS_PATH, help="Markdown file the section goes to")
    args = parser.parse_args()
    rows, medians = [], {}
    with tempfile.TemporaryDirectory(prefix="rtcn_collect_speed_") as tmp:
        for workers in args.workers:
            config = CollectConfig(
                root=Path(tmp) / f"w{workers}",
                repo_id="bench/collect",
                robots=args.robots,
                episodes=args.episodes,
                frames=args.frames,
                image_size=args.image_size,
                workers=workers,
            )
            frames = len(args.robots) * args.episodes * args.frames
            if not medians:  # untimed: this process's first simulator pays robosuite's imports and compiles
                warm_up = replace(config, robots=args.robots[:1], episodes=1, frames=2)
                collect_dataset(warm_up, show_progress=False, write=False)
            floor, collect = [], []
            for _ in range(args.repeats):  # alternating, so a slow spell of the machine hits both
                floor.append(frames / timed(config, write=False))
                collect.append(frames / timed(config, write=True))
            medians[workers] = statistics.median(floor), statistics.median(collect)
            overhead = 1 - medians[workers][1] / medians[workers][0]
            rows.append([workers, frames, spread(floor), spread(collect), f"{overhead:+.0%}"])
            print(rows[-1], flush=True)
    cameras = ", ".join(config.cameras)
    body = (
        f"{', '.join(args.robots)} x {args.episodes} episode(s) x {args.frames} frames, cameras {cameras} at "
        f"{args.image_size} px, randomization every frame; {args.repeats} runs of each, alternating, in one process "
        "after one untimed two-frame floor run. "
        "Floor = `collect_dataset(config, write=False)`: the collector itself (plan, worker processes, simulators, "
        "randomization, rendering, frame assembly) with the dataset writer switched off. Collect = "
        "`collect_dataset(config)`, i.e. `rtcn collect`: the same plus LeRobot's writer (streaming video encoding, "
        "parquet, finalize; with 1 worker on a thread beside the renderer), joining the episode parts and validating. "
        "frames/s: median (min-max) over the runs; "
        "writing overhead = 1 - collect / floor (medians).\n\n"
        + markdown_table(["workers", "frames per run", "floor frames/s", "collect frames/s", "writing overhead"], rows)
    )
    if len(medians) > 1:
        low, high = min(medians), max(medians)
        scaling = medians[high][1] / medians[low][1]
        body += f"\n\n{high} workers / {low} worker{'s' if low > 1 else ''}, collect medians: **{scaling:.2f}x**"
        body += f" (floor: {medians[high][0] / medians[low][0]:.2f}x). Goals: overhead <= 10%, 2 workers >= 1.7x."
    command = "python benchmarks/collect_speed.py " + " ".join(
        f"--{k.replace('_', '-')} {' '.join(map(str, v)) if isinstance(v, list) else v}"
        for k, v in vars(args).items()
        if k != "results"
    )
    print(body)
    print(f"wrote {write_section(TITLE, body, command=command, path=args.results)}")


if __name__ == "__main__":
    main()
