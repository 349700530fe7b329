"""What the lerobot-train loop costs on top of the bare tcn model: samples/s of both, same process.

    python benchmarks/train_speed.py [--root DATASET] [--steps 40] [--batch-size 8] [--workers 0 1 2] \\
        [--backends pyav torchcodec] [--vcodecs libsvtav1 h264] [--threads N] [--ref REF] [--results docs/RESULTS.md]

Each row is one fresh Python process (this script with --child) that, on `--threads` torch threads:

1. runs lerobot-train's own `train()` in-process with `rtcn train`'s command (`rtcn.runs.train.train_command`:
   the tcn policy's default config, the row's video backend and DataLoader workers, `--batch-size`);
   the loop's samples/s = batch / (`updt_s` + `data_s`), lerobot-train's own per-step timings, averaged
   over its log windows after the first (start-up);
2. before and after it, in the same process, times the bare model (the mean of the two is the row's): the
   same config's policy, preprocessor, optimizer and scheduler (lerobot's factories, as `train()` builds
   them) stepped with lerobot-train's own
   `update_policy` (forward, backward, gradient clipping, optimizer and scheduler step) on batches of the
   same dataset and batch size, drawn and preprocessed beforehand and held in memory.

Loop cost = bare samples/s / loop samples/s - 1: the extra time per sample the loop spends on data
(decoding, sampling, normalisation not hidden by the workers) and on sharing the CPU with its workers.
Without --root a small dataset (every arm x 2 episodes x 60 frames, 64 px) is collected first, once per
`--vcodecs` codec (same plan and seed), and every row is run on each. With `--ref`, every row is also run
with that git ref's `rtcn` package (checked out with `git worktree`; same venv, same datasets, same command)
first: the previous code's loop beside this tree's in one run. The section
goes to `--results` (docs/RESULTS.md by default, between its markers); point it elsewhere for a trial run.
"""

import argparse
import contextlib
import itertools
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from git_ref import REPO, checkout

TITLE = "Training speed: lerobot-train loop vs bare model"
_WINDOW = re.compile(r"updt_s:([0-9.]+) data_s:([0-9.]+)")
_BARE = "BARE_UPDATE_S "  # the child's line with the bare model's seconds per update


def loop_timings(log: str) -> tuple[float, float]:
    """Mean (update_s, data_s) per step over the log windows after the first (start-up)."""
    windows = np.array([[float(u), float(d)] for u, d in _WINDOW.findall(log)][1:])
    if len(windows) == 0:
        raise RuntimeError("lerobot-train logged fewer than two windows; raise --steps or lower --log-freq")
    update, data = windows.mean(axis=0)
    return float(update), float(data)


def bare_update_s(cfg, steps: int, cached: int = 4, warmup: int = 2) -> float:
    """Seconds per lerobot-train update of the bare model on `cached` in-memory batches (see the module doc)."""
    from accelerate import Accelerator
    from lerobot.datasets.factory import make_dataset
    from lerobot.optim.factory import make_optimizer_and_scheduler
    from lerobot.policies.factory import make_policy, make_pre_post_processors
    from lerobot.scripts.lerobot_train import update_policy
    from lerobot.utils.logging_utils import AverageMeter, MetricsTracker

    dataset = make_dataset(cfg)
    accelerator = Accelerator(cpu=True, step_scheduler_with_optimizer=False)
    policy = make_policy(cfg.policy, ds_meta=dataset.meta)
    preprocessor, _ = make_pre_post_processors(policy_cfg=cfg.policy, dataset_stats=dataset.meta.stats)
    optimizer, scheduler = make_optimizer_and_scheduler(cfg, policy)
    policy, optimizer, scheduler = accelerator.prepare(policy, optimizer, scheduler)
    loader = torch.utils.data.DataLoader(dataset, batch_size=cfg.batch_size, shuffle=True, drop_last=True)
    batches = []
    for batch in itertools.islice(loader, cached):
        for key in dataset.meta.camera_keys:  # as the loop does before its preprocessor
            if key in batch and batch[key].dtype == torch.uint8:
                batch[key] = batch[key].to(dtype=torch.float32) / 255.0
        batches.append(preprocessor(batch))
    meters = {name: AverageMeter(name, ":.3f") for name in ("loss", "grad_norm", "lr", "update_s")}
    tracker = MetricsTracker(cfg.batch_size, dataset.num_frames, dataset.num_episodes, meters)
    policy.train()

    def update(i: int) -> None:
        update_policy(
            tracker,
            policy,
            batches[i % len(batches)],
            optimizer,
            cfg.optimizer.grad_clip_norm,
            accelerator=accelerator,
            lr_scheduler=scheduler,
        )

    for i in range(warmup):
        update(i)
    start = time.perf_counter()
    for i in range(steps):
        update(i)
    return (time.perf_counter() - start) / steps


def child(threads: int, bare_steps: int, argv: list[str]) -> None:
    """One row, in this process: lerobot-train's train() on `argv`, then the bare model on its config."""
    from lerobot.configs import parser
    from lerobot.configs.train import TrainPipelineConfig
    from lerobot.scripts.lerobot_train import train
    from lerobot.utils.import_utils import register_third_party_plugins

    torch.set_num_threads(threads)
    register_third_party_plugins()

    @parser.wrap()
    def run(cfg: TrainPipelineConfig) -> None:
        cfg.validate()  # as train() does first: it fills in the optimizer and scheduler from the policy's presets
        before = bare_update_s(cfg, bare_steps)
        train(cfg)
        print(f"{_BARE}{json.dumps([before, bare_update_s(cfg, bare_steps)])}", flush=True)

    sys.argv = ["lerobot-train", *argv]
    run()


def measure_row(argv: list[str], threads: int, bare_steps: int, code: Path = REPO) -> tuple[str, list[float]]:
    """(the child's output, bare seconds per update before and after the loop) of one row run in a fresh
    process whose `rtcn` package (the policy lerobot-train loads) is the one at `code`."""
    cmd = [sys.executable, __file__, "--child", "--threads", str(threads), "--bare-steps", str(bare_steps), "--"]
    env = os.environ | {"PYTHONPATH": str(code)}
    proc = subprocess.run([*cmd, *argv], capture_output=True, text=True, env=env)
    out = proc.stdout + proc.stderr
    if proc.returncode != 0:
        raise RuntimeError(f"row failed (exit {proc.returncode}): {' '.join(argv)}\n{out[-3000:]}")
    bare = [json.loads(line[len(_BARE) :]) for line in proc.stdout.splitlines() if line.startswith(_BARE)]
    return out, bare[-1]


def dataset_codec(root: Path) -> str:
    """The codec of a dataset's first camera video, as LeRobot's info.json records it."""
    info = json.loads((root / "meta" / "info.json").read_text())
    return next(ft["info"]["video.codec"] for ft in info["features"].values() if ft["dtype"] == "video")


def measure(args: argparse.Namespace, work: Path, codes: dict[str, Path]) -> str:
    """Every (code, dataset, backend, workers) row; return the Markdown section body."""
    from results import markdown_table

    from rtcn.collect.run import collect_dataset
    from rtcn.configs.collect import CollectConfig
    from rtcn.data.locate import locate_dataset
    from rtcn.policies.tcn import TCNConfig
    from rtcn.robots import DEFAULT_ROBOTS
    from rtcn.runs.train import train_command

    datasets = {}  # video codec -> (repo id, root)
    if args.root is not None:
        repo_id, root = locate_dataset(args.root)
        datasets[dataset_codec(root)] = (repo_id, root)
    for vcodec in [] if args.root is not None else args.vcodecs:
        config = CollectConfig(
            root=work / f"dataset_{vcodec}",
            repo_id=f"local/train_speed_{vcodec}",
            robots=args.robots or list(DEFAULT_ROBOTS),
            episodes=args.episodes,
            frames=args.frames,
            image_size=64,
            seed=0,
            vcodec=vcodec,
        )
        collect_dataset(config, show_progress=False)
        datasets[vcodec] = locate_dataset(config.root)
    bare_steps = max(1, args.steps - args.log_freq)
    data_desc = (
        f"`{args.root}`"
        if args.root is not None
        else f"{len(args.robots or DEFAULT_ROBOTS)} arms x {args.episodes} episodes x {args.frames} frames at 64 px, collected first"
    )
    rows = []
    runs = itertools.product(codes.items(), datasets.items(), args.backends, args.workers)
    for n, ((name, code), (vcodec, (repo_id, root)), backend, workers) in enumerate(runs):
        out = work / f"run{n}_{vcodec}_{backend}_{workers}"
        overrides = [
            f"--dataset.video_backend={backend}",
            f"--num_workers={workers}",
            f"--log_freq={args.log_freq}",
        ]
        argv = train_command(root, repo_id, out, args.steps, args.batch_size, overrides=overrides)[1:]
        log, (before_s, after_s) = measure_row(argv, args.threads, bare_steps, code)
        bare_s = (before_s + after_s) / 2
        used = "pyav (fallback)" if backend != "pyav" and "Falling back to 'pyav'" in log else backend
        update, data = loop_timings(log)
        loop_sps, bare_sps = args.batch_size / (update + data), args.batch_size / bare_s
        rows.append(
            [
                name,
                vcodec,
                used,
                workers,
                f"{bare_sps:.1f}",
                f"{loop_sps:.1f}",
                f"{bare_sps / loop_sps - 1:+.0%}",
                f"{bare_s:.3f} ({before_s:.3f} / {after_s:.3f})",
                f"{update:.3f}",
                f"{data:.3f}",
                f"{args.recipe_steps * (update + data) / 60:.1f}",
            ]
        )
        print(rows[-1], flush=True)
    policy = TCNConfig(device="cpu")
    header = [
        "code",
        "video codec",
        "video backend",
        "loader workers",
        "bare model samples/s",
        "lerobot-train samples/s",
        "loop cost",
        "bare update s/step (before / after the loop)",
        "loop update s/step (updt_s)",
        "loop data wait s/step (data_s)",
        f"loop time of {args.recipe_steps} steps (min)",
    ]
    return (
        f"The tcn policy's default config ({policy.backbone}, tcn_weight {policy.tcn_weight:g}: "
        f"{len(policy.frame_offsets)} frame(s) x every camera per sample), batch {args.batch_size}, "
        f"{args.steps} steps per row (the first {args.log_freq}, lerobot-train's first log window, left out), "
        f"{args.threads} torch threads. Each row is one process: lerobot-train's `train()` with `rtcn train`'s "
        "command, with the bare model timed before and after it in the same process (their mean is the row's: "
        "the machine's speed drifts within a row). lerobot-train samples/s = batch / (updt_s + data_s), "
        "its own per-step timings. Bare model = the same policy, preprocessor, optimizer and scheduler stepped "
        f"{bare_steps} times by lerobot-train's `update_policy` (forward, backward, clipping, optimizer and "
        "scheduler) on preprocessed batches of the same dataset and size held in memory. Loop cost = bare "
        "samples/s / lerobot-train samples/s - 1 (goal: at most +15%). updt_s above the bare update is the CPU "
        "the loader's workers take from the model; data_s is the loading the workers do not hide. "
        f"Loop time of {args.recipe_steps} steps = {args.recipe_steps} x (updt_s + data_s): the loop alone, "
        "without lerobot-train's start-up, held-out evaluation and checkpoints. A ref's rows run that commit's "
        "`rtcn` package (the policy lerobot-train loads) in the same venv, on the same data, with the same "
        f"command. Data: {data_desc}.\n\n" + markdown_table(header, rows)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", type=Path, default=None, help="dataset to train on (default: collect one)")
    parser.add_argument(
        "--robots", nargs="+", default=None, help="arms of the collected dataset (default: robosuite's six)"
    )
    parser.add_argument("--episodes", type=int, default=2, help="episodes per arm of the collected dataset")
    parser.add_argument("--frames", type=int, default=60, help="frames per episode of the collected dataset")
    parser.add_argument("--steps", type=int, default=40, help="training steps per row")
    parser.add_argument("--log-freq", type=int, default=10, help="lerobot-train log window (the first is left out)")
    parser.add_argument("--batch-size", type=int, default=8, help="samples per step")
    parser.add_argument("--workers", type=int, nargs="+", default=[0, 1, 2], help="DataLoader workers to try")
    parser.add_argument("--backends", nargs="+", default=["pyav", "torchcodec"], help="video backends to try")
    parser.add_argument(
        "--vcodecs", nargs="+", default=["libsvtav1", "h264"], help="codecs of the collected datasets (not with --root)"
    )
    parser.add_argument("--ref", default=None, help="also run every row with this git ref's rtcn (the previous code)")
    parser.add_argument("--threads", type=int, default=torch.get_num_threads(), help="torch threads of each row")
    parser.add_argument("--title", default=TITLE, help="the docs/RESULTS.md section to write")
    parser.add_argument(
        "--recipe-steps",
        type=int,
        default=7200,
        help="steps of the run whose loop time a column gives (the shipped recipe's)",
    )
    parser.add_argument("--results", type=Path, default=None, help="Markdown file for the section (default: RESULTS)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--bare-steps", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("argv", nargs="*", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.threads, args.bare_steps, args.argv)
        return
    from results import RESULTS_PATH, write_section

    with tempfile.TemporaryDirectory(prefix="rtcn_train_speed_") as tmp, contextlib.ExitStack() as stack:
        codes = {"this tree": REPO}
        if args.ref is not None:
            code, commit = stack.enter_context(checkout(args.ref))
            codes = {f"`{args.ref}` ({commit})": code, **codes}
        body = measure(args, Path(tmp), codes)
    print(body)
    print(f"wrote {write_section(args.title, body, path=args.results or RESULTS_PATH)}")


if __name__ == "__main__":
    main()
