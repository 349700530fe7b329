"""Where an `rtcn eval` pair's time goes: the eval profiled by stage, against one whole `rtcn replay` process.

    python benchmarks/eval_profile.py --root DATASET [--policy CKPT] [--episodes 0 1] [--targets ROBOT ...]

Three runs, one after the other, on this machine: `rtcn replay` of the first episode onto the first target (a
whole process: start-up, one rendered replay, its video), timed; `rtcn eval` of episodes x targets (one
worker, the defaults otherwise), timed; the same eval under cProfile, whose cumulative times per stage (the
functions below) give each stage's share of the profiled run. cProfile slows Python more than native code, so
the shares are of the profiled run; the unprofiled wall time, per pair, is the number to compare with the
replay. The table goes into docs/RESULTS.md, "Eval cost per pair".
"""

import argparse
import cProfile
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results import markdown_table, write_section

import rtcn.eval.cross_robot  # noqa: F401  (the eval's imports, made before the profile starts)
from rtcn.pretrained import DEFAULT_POLICY

# Stage -> the functions (path suffix of their file, function name) whose cumulative time is that stage's; the
# indented stages are parts of the one above them.
STAGES = {
    "policy: read the episode (encoder, heads)": [("rtcn/policies/tcn/inference.py", "read_episode")],
    "policy: embeddings (alignment)": [("rtcn/policies/tcn/inference.py", "embed")],
    "source episode: decode the video": [("rtcn/data/episodes.py", "read")],
    "replays on robot B (all, floors included)": [("rtcn/sim/replay.py", "replay_trajectory")],
    "  of which the floors (true path, at the lead and at lead 0)": [("rtcn/eval/floor_cache.py", "achieved")],
    "  of which the settle moves (home to the path's start)": [("rtcn/sim/replay.py", "settle")],
    "  of which the OSC controller (robosuite, per physics step)": [
        ("robosuite/robots/fixed_base_robot.py", "control")
    ],
    "  of which rendering robot B": [("robosuite/environments/robot_env.py", "camera_rgb")],
    "simulators: build (robosuite)": [("robosuite/environments/base.py", "__init__")],
    "videos and GIFs": [("rtcn/video.py", "write_videos"), ("rtcn/video.py", "write_gif")],
    "checkpoint and dataset: open, load": [
        ("rtcn/runs/checkpoint.py", "load_checkpoint"),
        ("rtcn/data/index.py", "read_index"),
    ],
}


def timed_rtcn(*args: str) -> float:
    """Wall seconds of one `rtcn` process (start to exit); it must succeed."""
    start = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "rtcn.cli.main", *args], capture_output=True, text=True)
    if run.returncode != 0:
        raise SystemExit(f"rtcn {' '.join(args)} failed: {run.stderr[-2000:]}")
    return time.perf_counter() - start


def stage_seconds(stats: pstats.Stats) -> dict[str, float]:
    """Each stage's cumulative seconds in the profile (a function's cumulative time holds its recursive calls
    once)."""
    table = stats.stats  # (file, line, name) -> (calls, primitive calls, tottime, cumtime, callers)
    out = {}
    for stage, functions in STAGES.items():
        out[stage] = sum(
            cum
            for (file, _, name), (_, _, _, cum, _) in table.items()
            for suffix, wanted in functions
            if name == wanted and file.replace(os.sep, "/").endswith(suffix)
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", type=Path, required=True)
    parser.add_argument("--policy", default=os.path.relpath(DEFAULT_POLICY))
    parser.add_argument("--episodes", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--targets", nargs="+", default=["Panda", "Sawyer", "IIWA", "Jaco"])
    args = parser.parse_args()
    pairs = len(args.episodes) * len(args.targets)
    with tempfile.TemporaryDirectory() as tmp:
        replay_s = timed_rtcn("replay", "--root", str(args.root), "--episode", str(args.episodes[0]), "--robot",
                        args.targets[0], "--out", f"{tmp}/replay")  # fmt: skip
        argv = ["eval", "--policy", str(args.policy), "--root", str(args.root), "--workers", "1"]
        argv += ["--episodes", *map(str, args.episodes), "--targets", *args.targets]
        eval_s = timed_rtcn(*argv, "--out", f"{tmp}/eval")
        profile = Path(tmp) / "eval.prof"
        start = time.perf_counter()
        command = "from rtcn.cli.main import main; main(ARGV)"
        cProfile.runctx(command, {}, {"ARGV": [*argv, "--out", f"{tmp}/eval_profiled"]}, str(profile))
        profiled_s = time.perf_counter() - start
        seconds = stage_seconds(pstats.Stats(str(profile)))
    per_pair = eval_s / pairs
    rows = [[stage, f"{s:.1f}", f"{100 * s / profiled_s:.0f}%"] for stage, s in seconds.items()]
    body = (
        f"`rtcn eval --policy {args.policy}` on {len(args.episodes)} episode(s) x {len(args.targets)} target(s) "
        f"({', '.join(args.targets)}) of `{args.root}`, one worker, default settings: **{eval_s:.1f} s** from "
        f"start to exit, **{per_pair:.1f} s per pair**; one `rtcn replay` process (episode {args.episodes[0]} "
        f"onto {args.targets[0]}, rendered, with its video) **{replay_s:.1f} s**: a pair costs "
        f"**{per_pair / replay_s:.2f}x** a replay process (goal at most 0.2x).\n\n"
        f"Stages of the same eval under cProfile ({profiled_s:.1f} s in all, start-up imports excluded: they "
        "were made before it; cumulative seconds, so the indented rows are parts of the row above them; the rest "
        "is the figures, the report and Python's own overhead):\n\n"
        + markdown_table(["stage", "s (profiled)", "share"], rows)
    )
    write_section("Eval cost per pair", body)
    print(body)


if __name__ == "__main__":
    main()
