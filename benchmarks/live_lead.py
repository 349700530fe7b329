"""Live vs offline lag compensation: a policy watches source episodes and robot B imitates, in the
`rtcn_imitation` env (causal: each frame's target through the live filter, led `lead` frames by its velocity)
and as `rtcn eval` does it (offline: the whole smoothed path, sampled `lead` frames ahead).

    python benchmarks/live_lead.py --root DIR [--policy CKPT] [--episodes N ...] [--targets ROBOT ...]
        [--noise-ratios R ...]

The policy predicts every frame from that frame's images alone, so the same per-frame predictions feed
both; what differs is only what B is commanded. Errors are against the source's recorded path, frames
pooled over the episodes and targets: offline as `rtcn eval` reports imitation (smoothed at its default
cutoff, the target's measured lead) and unsmoothed; live with the measured lead (rtcn.sim.live_filter, at each
of `--noise-ratios`; the env's default is marked) and at lead 0 (the filtered targets, compensation off). The
live default is `rtcn eval`'s `causal` row. The table goes into docs/RESULTS.md.
"""

from pathlib import Path

import gymnasium as gym
import numpy as np
from results import markdown_table, write_section
from watch import Watch, watch_parser

import rtcn.envs  # noqa: F401  (registers the gym id)
from rtcn.envs.configuration import GYM_NAMESPACE, GYM_TASK
from rtcn.eval.cross_robot import CrossRobotEvalConfig
from rtcn.eval.smoothing import smooth_path
from rtcn.metrics import error_stats_cm
from rtcn.sim.lead import resolve_lead
from rtcn.sim.live_filter import LIVE_NOISE_RATIO
from rtcn.sim.replay import replay_trajectory

SMOOTHING_HZ = CrossRobotEvalConfig.smoothing_hz  # the eval's default cutoff, as `rtcn eval` runs


def live_achieved(
    root: Path,
    repo_id: str,
    source: str,
    target: str,
    episode: int,
    predicted: np.ndarray,
    gripper: float,
    lead: float,
    noise_ratio: float,
) -> np.ndarray:
    """Robot `target`'s achieved path in the env, stepped with the per-frame predictions as its actions."""
    env = gym.make(
        f"{GYM_NAMESPACE}/{GYM_TASK}",
        root=root,
        repo_id=repo_id,
        source_robot=source,
        target_robot=target,
        episodes=[episode],
        lead=lead,
        noise_ratio=noise_ratio,
    )
    env.reset(seed=0)
    achieved = []
    for target_pos in predicted:
        env.step(np.append(target_pos, gripper))
        achieved.append(env.unwrapped.sim.frame().eef_pos)
    env.close()
    return np.asarray(achieved, dtype=np.float64)


def main() -> None:
    parser = watch_parser(__doc__, ["Sawyer", "Jaco"])
    parser.add_argument("--noise-ratios", type=float, nargs="+", default=[LIVE_NOISE_RATIO], help="live filters")
    args = parser.parse_args()
    watch = Watch.open(args)
    index, runner, reader, gripper, episodes = watch.index, watch.runner, watch.reader, watch.gripper, watch.episodes
    offline_label = f"offline, as `rtcn eval`: the whole predicted path smoothed at {SMOOTHING_HZ:g} Hz, led tau"
    unsmoothed_label = "offline, unsmoothed (`rtcn eval`'s `unsmoothed` baseline): the per-frame path, led tau"
    # Live runs: label -> (led by the target's lead?, the filter's noise ratio).
    live = {
        f"live (`rtcn_imitation` env): the causal filter at noise ratio {r:g}, led tau by its velocity"
        + (" (the env's default, `rtcn eval`'s `causal` row)" if r == LIVE_NOISE_RATIO else ""): (True, r)
        for r in args.noise_ratios
    }
    live["live, lead 0 (compensation off): the filtered targets"] = (False, LIVE_NOISE_RATIO)
    runs: dict[str, list[np.ndarray]] = {name: [] for name in [offline_label, unsmoothed_label, *live]}
    trues = []
    for episode in episodes:
        ep = reader.read(episode)
        true = np.asarray(ep.eef_pos, dtype=np.float64)
        images = {cam: ep.images[cam] for cam in runner.cameras if cam in ep.images}
        predicted = runner.predict_eef(images, camera_labels=ep.camera_labels)
        for target in args.targets:
            lead = resolve_lead(target, index.fps, None)
            for name, path in (
                (offline_label, smooth_path(predicted, index.fps, SMOOTHING_HZ)),
                (unsmoothed_label, predicted),
            ):
                held = np.full(len(true), gripper)
                runs[name].append(
                    replay_trajectory(target, path, held, [], index.image_size, fps=index.fps, lead=lead).achieved
                )
            for name, (led, ratio) in live.items():
                runs[name].append(
                    live_achieved(
                        index.root,
                        index.repo_id,
                        ep.robot,
                        target,
                        episode,
                        predicted,
                        gripper,
                        lead if led else 0.0,
                        ratio,
                    )
                )
            trues.append(true)
            print(episode, ep.robot, target, [round(error_stats_cm(v[-1], true)["mean"], 3) for v in runs.values()])
    true = np.concatenate(trues)
    stats = {name: error_stats_cm(np.concatenate(paths), true) for name, paths in runs.items()}
    header = ["imitation", "mean (cm)", "p95 (cm)", "/ offline (means)"]
    rows = [
        [name, f"{s['mean']:.2f}", f"{s['p95']:.2f}", f"{s['mean'] / stats[offline_label]['mean']:.2f}x"]
        for name, s in stats.items()
    ]
    dataset = watch.dataset_phrase()
    body = (
        f"Policy `{args.policy}` watching {len(episodes)} source episode(s) of a dataset from `rtcn collect` "
        f"({dataset}), sources {', '.join(sorted(set(index.robots[e] for e in episodes)))}, targets "
        f"{', '.join(args.targets)}; tau is "
        "each target's measured lead (`rtcn.sim.lead.CONTROLLER_LEAD_FRAMES`). Errors against the source's "
        "recorded path, frames pooled.\n\n" + markdown_table(header, rows)
    )
    write_section("Live vs offline lag compensation", body)
    print(body)


if __name__ == "__main__":
    main()
