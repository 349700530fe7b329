"""`rtcn demo`: the whole job on a tiny default (collect, replay, train, cross-robot eval) in outputs/demo/.

The shipped default policy (rtcn/pretrained, trained by recipes/make_default_policy.sh on other episodes) is
evaluated cross-robot on the episodes the demo collects, which shows imitation that works; a policy the demo
trains itself for a few steps shows the training path runs (its losses, held-out included, in the report).
"""

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rtcn.cli.flags import add_command, add_config_flags, config_from_args
from rtcn.cli.replay import replay_episode
from rtcn.configs.collect import CollectConfig
from rtcn.configs.eval import CrossRobotEvalConfig
from rtcn.errors import RtcnError, check_positive
from rtcn.eval.report import markdown_table
from rtcn.output_dir import replacing
from rtcn.pretrained import DEFAULT_POLICY, default_policy_cameras
from rtcn.robots import DEFAULT_ROBOTS, ROBOTS, check_robots
from rtcn.runs.train_log import Curves, read_train_log

if TYPE_CHECKING:
    from rtcn.eval.metrics_schema import EvalMetrics


@dataclass
class DemoConfig:
    out: Path = Path("outputs/demo")
    robots: list[str] = field(default_factory=lambda: list(DEFAULT_ROBOTS))  # the first one's episode 0 is replayed
    episodes: int = 2  # per robot
    frames: int = 25
    image_size: int = 128  # as the shipped policy's training data (it resizes to its own 64 px)
    cameras: list[str] = field(default_factory=default_policy_cameras)  # the shipped policy's
    # Robot B for the shipped policy's imitation: the arm with the most controller lag (every target costs
    # replays per source episode; the eval is the demo's longest stage).
    targets: list[str] = field(default_factory=lambda: ["Sawyer"])
    workers: int = 2  # collection and eval processes
    seed: int = 2026  # not the shipped policy's training seed: every episode is new to it
    train_steps: int = 20
    batch_size: int = 8


def contact_sheet(root: Path, out: Path, frames_per_robot: int = 4, episodes: list[int] | None = None) -> Path:
    """One row per robot (first episode of each), or per episode of `episodes` (a collection of generated arms
    is one robot), a few frames across, all cameras side by side, each with the end-effector's recorded pixel
    marked (the camera labels, where the dataset has them)."""
    import imageio.v3 as iio

    from rtcn.data.episodes import EpisodeReader
    from rtcn.data.features import EEF_PIXEL, camera_label_key
    from rtcn.video import mark_pixel

    def view(ep, cam: str, t: int) -> np.ndarray:
        pixel = ep.camera_labels.get(camera_label_key(cam, EEF_PIXEL))
        return ep.images[cam][t] if pixel is None else mark_pixel(ep.images[cam][t], pixel[t])

    reader = EpisodeReader.open(root)
    if episodes is None:
        firsts: dict[str, int] = {}
        for ep, robot in enumerate(reader.index.robots):
            firsts.setdefault(robot, ep)
        episodes = [firsts[robot] for robot in ROBOTS if robot in firsts]
    rows = []
    for index in episodes:
        ep = reader.read(index)
        picks = np.linspace(0, len(ep) - 1, frames_per_robot).round().astype(int)
        rows.append(
            np.concatenate([np.concatenate([view(ep, c, t) for c in ep.cameras], axis=1) for t in picks], axis=1)
        )
    iio.imwrite(out, np.concatenate(rows, axis=0))
    return out


def run_demo(config: DemoConfig) -> Path:
    """Collect, replay, train with lerobot-train, evaluate cross-robot; report in `config.out`/report.md."""
    from rtcn.collect.run import collect_dataset
    from rtcn.data.index import read_index
    from rtcn.eval.cross_robot import run_eval
    from rtcn.runs.checkpoint import LOG_FILE
    from rtcn.runs.train import run_training

    out = Path(config.out)
    root = out / "dataset"
    collection = CollectConfig(
        root=root,
        repo_id="local/rtcn_demo",
        robots=config.robots,
        episodes=config.episodes,
        frames=config.frames,
        image_size=config.image_size,
        cameras=config.cameras,
        workers=config.workers,
        seed=config.seed,
    )
    # Every flag is checked before the old demo folder is replaced.
    collection.validate(check_root=False)
    check_robots(config.targets)
    for flag, value in (("--train-steps", config.train_steps), ("--batch-size", config.batch_size)):
        check_positive(flag, value)
    if config.episodes < 2:
        raise RtcnError(
            f"--episodes must be at least 2 (the demo holds out each arm's last one), got {config.episodes}"
        )
    if out.exists() and not out.is_dir():
        raise RtcnError(f"--out {out} is a file; give a folder (it is replaced)")
    # The old folder comes back if anything below fails.
    with replacing(out):
        print(f"[1/5] collecting {len(config.robots)} arms x {config.episodes} episodes x {config.frames} frames")
        collect_dataset(collection)
        print(f"[2/5] replaying {config.robots[0]} episode 0 on Sawyer (the ground-truth-replay floor)")
        replay = replay_episode(root, 0, "Sawyer", out / "replay")
        print(
            f"[3/5] training the tcn policy with lerobot-train ({config.train_steps} steps, last episode of each arm held out)"
        )
        log_freq = max(1, config.train_steps // 6)
        run_dir = run_training(
            root,
            "local/rtcn_demo",
            out / "train",
            steps=config.train_steps,
            batch_size=config.batch_size,
            overrides=[
                f"--dataset.eval_split={1 / config.episodes}",
                f"--eval_steps={max(1, config.train_steps // 2)}",
                f"--log_freq={log_freq}",
                f"--save_freq={config.train_steps}",
                "--num_workers=0",
            ],
            quiet=True,
        )
        print(
            f"[4/5] cross-robot eval of the shipped policy on each arm's first new episode, {' and '.join(config.targets)} imitating"
        )
        dataset = read_index(root)
        firsts = sorted({robot: ep for ep, robot in reversed(list(enumerate(dataset.robots)))}.values())
        shipped = run_eval(
            CrossRobotEvalConfig(
                policy=str(DEFAULT_POLICY),
                root=root,
                out=out / "eval_pretrained",
                episodes=firsts,
                targets=config.targets,
                workers=config.workers,
            ),
            dataset=dataset,
        )
        print("[5/5] writing the report")
        write_report(config, out, root, replay, shipped, read_train_log(run_dir / LOG_FILE, log_freq))
    report = out / "report.md"
    print(f"report: {report}")
    return report


def imitation_summary(metrics: "EvalMetrics") -> str:
    """The headline errors of one `rtcn eval` (cm, pooled over every frame) as a Markdown table."""
    from rtcn.eval.metrics_schema import MEAN_POSITION

    overall = metrics.aggregate.overall
    mean_position = overall.baselines[MEAN_POSITION]
    rows = [
        ["prediction (policy, smoothed)", overall.prediction_cm],
        ["prediction (mean position)", mean_position.prediction_cm],
        ["imitation (robot B following the prediction)", overall.imitation_cm],
        ["imitation (robot B at the mean position)", mean_position.imitation_cm],
        ["floor (robot B replaying the true path)", overall.floor_cm],
        ["floor at lead 0 (uncompensated)", overall.floor_uncompensated_cm],
    ]
    table = markdown_table(
        ["error (cm)", "median", "mean", "p95"],
        [[name, f"{s.median:.2f}", f"{s.mean:.2f}", f"{s.p95:.2f}"] for name, s in rows],
    )
    return f"{table}\n\nImitation / floor (means): {overall.imitation_over_floor:.2f}."


def write_report(
    config: DemoConfig, out: Path, root: Path, replay: dict, shipped: "EvalMetrics", curves: Curves
) -> None:
    from rtcn.data.locate import read_collection
    from rtcn.eval.plots import plot_loss_curves

    sheet = contact_sheet(root, out / "contact_sheet.png")
    losses = plot_loss_curves(curves, out / "train_losses.png")
    train_loss, held_out_loss = curves["train/loss"][1], curves["eval/loss"][1]
    collection = read_collection(root)
    err = replay["tracking_error_cm"]
    tracking = markdown_table(
        ["robot", "mean", "p95"],
        [[robot, f"{v['mean']:.2f}", f"{v['p95']:.2f}"] for robot, v in collection["tracking_error_cm"].items()],
    )
    (out / "report.md").write_text(
        f"""# rtcn demo (smoke run)

A small run ({config.episodes} episodes x {config.frames} frames per arm, {config.image_size} px, seed
{config.seed}): collection, ground-truth replay, the shipped policy imitating cross-robot, and a
{config.train_steps}-step training through lerobot-train. Full numbers: docs/learning.md and docs/RESULTS.md.

## Dataset
`{root}`: {len(config.robots) * config.episodes} episodes, cameras {", ".join(collection["cameras"])},
randomization `{collection["randomize"]}`, seed {collection["seed"]}.

![contact sheet]({sheet.name})

The magenta cross on each frame is the end-effector's recorded pixel in that camera
(`observation.cameras.<cam>.eef_pixel`, the keypoint reader's label).

Tracking error of the collecting arm (commanded vs achieved end-effector, cm):

{tracking}

## Ground-truth replay: {config.robots[0]} episode 0 on Sawyer
Sawyer replaying {config.robots[0]}'s recorded end-effector path, commanded {replay["lead_frames"]:g} frames ahead
(its controller lag): mean {err["mean"]:.2f} cm, median {err["median"]:.2f} cm,
p95 {err["p95"]:.2f} cm, max {err["max"]:.2f} cm. Video: `{Path(replay["video"]).relative_to(out)}`.

## The shipped policy watching robot A, robot B imitating
`{DEFAULT_POLICY.name}` (rtcn/pretrained, model card: its README.md) never saw these episodes: a new seed,
{len(shipped.evaluated_episodes)} source episodes x {len(shipped.aggregate.matrix.targets)} target arms.

{imitation_summary(shipped)}

Report with the source x target heatmap, predicted vs true paths and the video of robot B following robot A:
[eval_pretrained/report.md](eval_pretrained/report.md).

## Smoke training
lerobot-train run: `train/` (log: `train/train.log`), {config.train_steps} steps of batch {config.batch_size} on
every arm's episodes but the last, which it holds out: training loss {train_loss[0]:.3f} -> {train_loss[-1]:.3f},
held-out loss {held_out_loss[0]:.3f} -> {held_out_loss[-1]:.3f}. It shows the training path runs, not how well
a trained policy does (the shipped policy above is that).

![losses]({losses.name})

Its checkpoint evaluates like any other: `rtcn eval --policy {out / "train"} --root {root} --out {out / "eval"}`.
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
            "robots": "arms to collect (the first one's episode 0 is replayed on Sawyer)",
            "episodes": "episodes per robot",
            "frames": "frames per episode",
            "image_size": "image side in pixels",
            "cameras": "views to film, by default the ones the shipped policy reads",
            "targets": "arms that imitate the shipped policy's prediction",
            "workers": "collection and eval processes",
            "seed": "collection seed",
            "train_steps": "lerobot-train optimizer steps",
            "batch_size": "lerobot-train batch size",
        },
    )
    p.set_defaults(func=handle_demo)


def handle_demo(args: argparse.Namespace) -> None:
    run_demo(config_from_args(DemoConfig, args))
