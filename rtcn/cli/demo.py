"""`rtcn demo`: the whole job on a tiny default (collect, replay, train, cross-robot eval) in outputs/demo/.

A smoke run: tiny data, a few seconds of motion per arm. Real numbers come from recipes/benchmark.sh.
"""

import argparse
import shutil
from dataclasses import dataclass
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from rtcn.cli.flags import add_command, add_config_flags, config_from_args
from rtcn.cli.replay import replay_episode
from rtcn.collect import CollectConfig, collect_dataset
from rtcn.data.episodes import load_episode
from rtcn.data.index import read_index
from rtcn.data.locate import read_collection
from rtcn.eval.cross_robot import CrossRobotEvalConfig, run_eval
from rtcn.eval.report import markdown_table
from rtcn.robots import ROBOTS
from rtcn.runs.train import run_training


@dataclass
class DemoConfig:
    out: Path = Path("outputs/demo")
    episodes: int = 2  # per robot
    frames: int = 40
    image_size: int = 96
    workers: int = 1
    seed: int = 0
    train_steps: int = 60
    batch_size: int = 8


def contact_sheet(root: Path, out: Path, frames_per_robot: int = 4) -> Path:
    """One row per robot (first episode of each), a few frames across, all cameras side by side."""
    firsts: dict[str, int] = {}
    for ep, robot in enumerate(read_index(root).robots):
        firsts.setdefault(robot, ep)
    rows = []
    for robot in ROBOTS:
        if robot not in firsts:
            continue
        ep = load_episode(root, firsts[robot])
        picks = np.linspace(0, len(ep) - 1, frames_per_robot).round().astype(int)
        rows.append(
            np.concatenate([np.concatenate([ep.images[c][t] for c in ep.cameras], axis=1) for t in picks], axis=1)
        )
    iio.imwrite(out, np.concatenate(rows, axis=0))
    return out


def run_demo(config: DemoConfig) -> Path:
    """Collect, replay, train with lerobot-train, evaluate cross-robot; report in `config.out`/report.md."""
    out = Path(config.out)
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    root = out / "dataset"
    print(f"[1/5] collecting {len(ROBOTS)} arms x {config.episodes} episodes x {config.frames} frames")
    collect_dataset(
        CollectConfig(
            root=root,
            repo_id="local/rtcn_demo",
            episodes=config.episodes,
            frames=config.frames,
            image_size=config.image_size,
            workers=config.workers,
            seed=config.seed,
        )
    )
    print("[2/5] replaying Panda episode 0 on Sawyer (the ground-truth-replay floor)")
    replay = replay_episode(root, 0, "Sawyer", out / "replay")
    print(
        f"[3/5] training the tcn policy with lerobot-train ({config.train_steps} steps, last episode of each arm held out)"
    )
    run_dir = run_training(
        root,
        "local/rtcn_demo",
        out / "train",
        steps=config.train_steps,
        batch_size=config.batch_size,
        overrides=[
            f"--dataset.eval_split={1 / config.episodes}",
            f"--eval_steps={max(1, config.train_steps // 3)}",
            f"--log_freq={max(1, config.train_steps // 6)}",
            f"--save_freq={config.train_steps}",
            "--num_workers=0",
        ],
        quiet=True,
    )
    print("[4/5] cross-robot eval on the held-out episodes: every source arm x every target arm")
    metrics = run_eval(CrossRobotEvalConfig(policy=run_dir, root=root, out=out / "eval"))
    print("[5/5] writing the report")
    write_report(config, out, root, replay, metrics)
    report = out / "report.md"
    print(f"report: {report}")
    return report


def write_report(config: DemoConfig, out: Path, root: Path, replay: dict, metrics: dict) -> None:
    sheet = contact_sheet(root, out / "contact_sheet.png")
    collection = read_collection(root)
    err = replay["tracking_error_cm"]
    tracking = markdown_table(
        ["robot", "mean", "p95"],
        [[robot, f"{v['mean']:.2f}", f"{v['p95']:.2f}"] for robot, v in collection["tracking_error_cm"].items()],
    )
    (out / "report.md").write_text(
        f"""# rtcn demo (smoke run)

This is a tiny smoke run ({config.episodes} episodes x {config.frames} frames per arm, {config.image_size} px,
{config.train_steps} training steps): it shows that the pipeline runs end to end, not how well it works; its
errors are those of a barely trained policy. For real numbers run `recipes/benchmark.sh` (docs/RESULTS.md).

## Dataset
`{root}`: {len(ROBOTS) * config.episodes} episodes, cameras {", ".join(collection["cameras"])},
randomization `{collection["randomize"]}`, seed {collection["seed"]}.

![contact sheet]({sheet.name})

Tracking error of the collecting arm (commanded vs achieved end-effector, cm):

{tracking}

## Ground-truth replay: Panda episode 0 on Sawyer
Sawyer replaying Panda's recorded end-effector path: mean {err["mean"]:.2f} cm, median {err["median"]:.2f} cm,
p95 {err["p95"]:.2f} cm, max {err["max"]:.2f} cm. Video: `{Path(replay["video"]).relative_to(out)}`.

## Training and cross-robot eval
lerobot-train run: `train/` (log: `train/train.log`). The eval report, with the 4x4 imitation-error heatmap,
loss curves, predicted vs true paths, embedding plots and the side-by-side video: [eval/report.md](eval/report.md)
(metrics: `eval/metrics.json`, {len(metrics.get("pairs", []))} source-target pairs).
"""
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "demo",
        help="run the whole pipeline on a tiny default and write outputs/demo/report.md",
        description="Smoke run of rtcn on tiny data (what `make demo` runs). Real numbers: recipes/benchmark.sh.",
    )
    add_config_flags(
        p,
        DemoConfig,
        {
            "out": "output folder (replaced)",
            "episodes": "episodes per robot",
            "frames": "frames per episode",
            "image_size": "image side in pixels",
            "workers": "collection processes",
            "seed": "collection seed",
            "train_steps": "lerobot-train optimizer steps",
            "batch_size": "lerobot-train batch size",
        },
    )
    p.set_defaults(func=handle_demo)


def handle_demo(args: argparse.Namespace) -> None:
    run_demo(config_from_args(DemoConfig, args))
