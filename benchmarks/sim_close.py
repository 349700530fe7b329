"""What a simulator's close costs: `ArmSim.close` against robosuite's own `env.close()` (the previous close,
whose MjSim.free() runs a full gc.collect), in one process with the eval's imports (torch, LeRobot) loaded.

    python benchmarks/sim_close.py [--robot Panda] [--repeats 5]

Each repeat builds two simulators (with a camera, so a renderer context is freed) and closes one each way,
alternating which goes first; the table gives each way's median and the ratio. The table goes into
docs/RESULTS.md, "Simulator close".
"""

import argparse
import gc
import statistics
import time

from results import markdown_table, write_section

import rtcn.eval.cross_robot  # noqa: F401  (the eval's imports: the objects a full collection walks)
from rtcn.sim.env import ArmSim


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robot", default="Panda")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    ways = {
        "robosuite's env.close() (the previous ArmSim.close)": lambda sim: sim.env.close(),
        "ArmSim.close": ArmSim.close,
    }
    seconds: dict[str, list[float]] = {name: [] for name in ways}
    for repeat in range(args.repeats):
        order = list(ways) if repeat % 2 == 0 else list(reversed(ways))
        for name in order:
            sim = ArmSim(args.robot, ["front"], 64, 20)
            start = time.perf_counter()
            ways[name](sim)
            seconds[name].append(time.perf_counter() - start)
    medians = {name: statistics.median(values) for name, values in seconds.items()}
    previous, now = medians.values()
    rows = [[name, f"{m:.3f}", f"{previous / m:.1f}x"] for name, m in medians.items()]
    body = (
        f"{args.robot} with one 64 px camera, closed {args.repeats} times each way, alternating, in one process with "
        f"`rtcn.eval.cross_robot` imported ({len(gc.get_objects())} objects tracked by the collector at the end).\n\n"
        + markdown_table(["close", "median (s)", "speed-up"], rows)
        + f"\n\nArmSim.close is **{previous / now:.0f}x** faster than the previous close."
    )
    write_section("Simulator close", body)
    print(body)


if __name__ == "__main__":
    main()
