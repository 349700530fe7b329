"""What MuJoCo's planar reflections cost a render, and what they change in the picture, on every arm.

    python benchmarks/render_cost.py [--robots ROBOT ...] [--image-size 64] [--renders 60]

Each arm runs in a process of its own (one GL context each), at its home pose in the default scene: every
camera is rendered `--renders` times with reflections and as many without, interleaved in halves so that the
machine's drift falls on both; the table gives the mean milliseconds per render and the share of pixels
the reflections change. `rtcn eval` renders robot B without them (docs/eval.md).
"""

import argparse
import json
import subprocess
import sys
import time

import numpy as np
from results import markdown_table, write_section

TITLE = "Render cost: planar reflections"


def measure(robot: str, image_size: int, renders: int) -> dict:
    """In this process: per camera, ms per render with and without reflections, and the pixels they change."""
    import mujoco

    from rtcn.sim.env import ArmSim

    out = {}
    with ArmSim(robot, ["front", "side"], image_size) as sim:
        flags = sim.sim._render_context_offscreen.scn.flags
        for camera in sim.cameras:
            images, seconds = {}, {True: 0.0, False: 0.0}
            for _ in range(2):  # in halves, interleaved
                for reflections in (True, False):
                    flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = int(reflections)
                    start = time.perf_counter()
                    for _ in range(renders // 2):
                        images[reflections] = sim.sim.render(
                            camera_name=camera, width=image_size, height=image_size, depth=False
                        )
                    seconds[reflections] += time.perf_counter() - start
            diff = np.abs(images[True].astype(int) - images[False].astype(int)).max(axis=-1)
            out[camera] = {
                "with_ms": seconds[True] / renders * 1000,
                "without_ms": seconds[False] / renders * 1000,
                "changed": float((diff > 0).mean()),
                "max_levels": int(diff.max()),
            }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", nargs="+", default=["Panda", "Sawyer", "IIWA", "Jaco", "Kinova3", "UR5e"])
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--renders", type=int, default=60, help="renders per camera and setting")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # internal: measure this robot, print JSON
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.one, args.image_size, args.renders)))
        return
    rows = []
    for robot in args.robots:
        cmd = [sys.executable, __file__, "--one", robot, "--image-size", str(args.image_size)]
        result = subprocess.run([*cmd, "--renders", str(args.renders)], capture_output=True, text=True, check=True)
        for camera, m in json.loads(result.stdout.strip().splitlines()[-1]).items():
            saved = 1 - m["without_ms"] / m["with_ms"]
            rows.append(
                [robot, camera, f"{m['with_ms']:.1f}", f"{m['without_ms']:.1f}", f"{saved:.0%}"]
                + [f"{m['changed']:.1%}", str(m["max_levels"])]
            )
        print(rows[-2:], flush=True)
    header = ["robot", "camera", "ms per render, reflections", "without", "time saved", "pixels changed"]
    body = (
        f"Each arm at its home pose in the default scene, {args.image_size} px, {args.renders} renders per camera "
        "and setting (MuJoCo's software EGL renderer on this machine's CPUs). Pixels changed: the share of "
        "pixels whose colour differs with and without reflections; the last column is the largest difference in "
        "any channel, of 255.\n\n" + markdown_table([*header, "largest change (levels)"], rows)
    )
    write_section(TITLE, body)
    print(body)


if __name__ == "__main__":
    main()
