"""What a render costs on every arm, and what it changes in the picture, with and without one saving:
MuJoCo's planar reflections (`--compare reflections`) or robosuite's full visual meshes against rtcn's
simplified ones (`--compare meshes`, rtcn.sim.meshes).

    python benchmarks/render_cost.py [--compare reflections|meshes] [--robots ROBOT ...] [--image-size 64]
                                     [--renders 60]

Each arm runs in a process of its own (its GL contexts), at its home pose in the default scene: every camera
is rendered `--renders` times in each setting, interleaved in halves so that the machine's drift falls on
both; the table gives the mean milliseconds per render, the share of pixels the saving changes and, for the
meshes, the intersection over union of the arm's silhouette (its segmentation mask) in the two settings.
"""

import argparse
import json
import subprocess
import sys
import time
from collections.abc import Callable
from contextlib import ExitStack

import numpy as np
from results import markdown_table, write_section

TITLES = {"reflections": "Render cost: planar reflections", "meshes": "Render cost: simplified meshes"}
SETTINGS = {"reflections": ("reflections", "without"), "meshes": ("full meshes", "simplified")}
CHANGED_LEVELS = 32  # a pixel counts as changed (meshes) when a channel moves by more than this, of 255


def renderers(stack: ExitStack, compare: str, robot: str, image_size: int) -> dict[str, tuple[Callable, Callable]]:
    """Per setting, (render(camera) -> image, robot_mask(camera) -> (H, W) bool), the arm at its home pose."""
    import mujoco

    from rtcn.sim.env import ArmSim

    def render(sim: ArmSim, before: Callable[[], None] = lambda: None) -> Callable:
        def image(camera: str) -> np.ndarray:
            before()
            return sim.render_image(camera)

        return image

    if compare == "meshes":
        sims = {
            d: stack.enter_context(ArmSim(robot, ["front", "side"], image_size, mesh_detail=d))
            for d in ("full", "simplified")
        }
        full, simple = sims["full"], sims["simplified"]
        return {"a": (render(full), full.robot_pixels), "b": (render(simple), simple.robot_pixels)}
    sim = stack.enter_context(ArmSim(robot, ["front", "side"], image_size))
    flags = sim.sim._render_context_offscreen.scn.flags

    def reflections(on: bool) -> Callable[[], None]:
        return lambda: flags.__setitem__(mujoco.mjtRndFlag.mjRND_REFLECTION, int(on))

    return {
        "a": (render(sim, reflections(True)), sim.robot_pixels),
        "b": (render(sim, reflections(False)), sim.robot_pixels),
    }


def measure(compare: str, robot: str, image_size: int, renders: int) -> dict:
    """In this process: per camera, ms per render in settings a and b, the pixels b changes, the masks' IoU."""
    out = {}
    with ExitStack() as stack:
        settings = renderers(stack, compare, robot, image_size)
        for camera in ("front", "side"):
            images, seconds = {}, {"a": 0.0, "b": 0.0}
            for _ in range(2):  # in halves, interleaved
                for key, (render, _) in settings.items():
                    start = time.perf_counter()
                    for _ in range(renders // 2):
                        images[key] = render(camera)
                    seconds[key] += time.perf_counter() - start
            diff = np.abs(images["a"].astype(int) - images["b"].astype(int)).max(axis=-1)
            masks = [robot_mask(camera) for _, robot_mask in settings.values()]
            out[camera] = {
                "a_ms": seconds["a"] / renders * 1000,
                "b_ms": seconds["b"] / renders * 1000,
                "changed": float((diff > 0).mean()),
                "changed_much": float((diff > CHANGED_LEVELS).mean()),
                "max_levels": int(diff.max()),
                "iou": float((masks[0] & masks[1]).sum() / max((masks[0] | masks[1]).sum(), 1)),
            }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--compare", choices=list(TITLES), default="reflections")
    parser.add_argument("--robots", nargs="+", default=["Panda", "Sawyer", "IIWA", "Jaco", "Kinova3", "UR5e"])
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--renders", type=int, default=60, help="renders per camera and setting")
    parser.add_argument("--one", help=argparse.SUPPRESS)  # internal: measure this robot, print JSON
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.compare, args.one, args.image_size, args.renders)))
        return
    a, b = SETTINGS[args.compare]
    rows = []
    for robot in args.robots:
        cmd = [sys.executable, __file__, "--one", robot, "--compare", args.compare]
        cmd += ["--image-size", str(args.image_size), "--renders", str(args.renders)]
        result = subprocess.run(cmd, capture_output=True, text=True, check=True)
        for camera, m in json.loads(result.stdout.strip().splitlines()[-1]).items():
            row = [robot, camera, f"{m['a_ms']:.1f}", f"{m['b_ms']:.1f}"]
            if args.compare == "meshes":
                row += [f"{m['a_ms'] / m['b_ms']:.2f}x", f"{m['changed_much']:.1%}", f"{m['iou']:.3f}"]
            else:
                row += [f"{1 - m['b_ms'] / m['a_ms']:.0%}", f"{m['changed']:.1%}", str(m["max_levels"])]
            rows.append(row)
        print(rows[-2:], flush=True)
    if args.compare == "meshes":
        header = ["robot", "camera", f"ms per render, {a}", b, "speed-up"]
        header += [f"pixels changed > {CHANGED_LEVELS} levels", "silhouette IoU"]
        changed = (
            f"Pixels changed: the share of pixels whose colour moves by more than {CHANGED_LEVELS} of 255 levels in "
            "a channel; silhouette IoU: the arm's segmentation masks (arm, gripper, mount) in the two renders."
        )
    else:
        header = ["robot", "camera", f"ms per render, {a}", b, "time saved", "pixels changed"]
        header += ["largest change (levels)"]
        changed = (
            "Pixels changed: the share of pixels whose colour differs with and without reflections; the last "
            "column is the largest difference in any channel, of 255."
        )
    body = (
        f"Each arm at its home pose in the default scene, {args.image_size} px, {args.renders} renders per camera "
        f"and setting (MuJoCo's software EGL renderer on this machine's CPUs). {changed}\n\n"
        + markdown_table(header, rows)
    )
    write_section(TITLES[args.compare], body)
    print(body)


if __name__ == "__main__":
    main()
