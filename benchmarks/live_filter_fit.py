"""Fit the live filter's noise ratio (rtcn.sim.live_filter.LIVE_NOISE_RATIO) on a policy's predictions of
training episodes: robot B imitates each one in the simulator, as the `rtcn_imitation` env commands it.

    python benchmarks/live_filter_fit.py --root DIR [--policy CKPT] [--episodes N ...] [--targets ROBOT ...]
        [--ratios R ...]

DIR should hold episodes of the policy's training collection, never the episodes an eval watches: best its
held-out ones (--episodes: LeRobot's split of the recipe's collection), whose per-frame noise is the noise of
episodes the policy did not learn. The policy predicts
every frame of every episode; for each noise ratio, each target replays the live filter's commands
(`filter_path` at the target's measured lead, then at lead 0: exactly the env's commands, unrendered), and
the imitation error against the recorded path is pooled over episodes and targets. The ratio with the
least mean imitation error is printed for LIVE_NOISE_RATIO (set by hand). Beside it, the same imitation of
the offline zero-phase path (`rtcn eval`'s headline, non-causal), and each command's distance to the recorded
path tau frames later, where it should be; for that distance also the best any linear causal filter of the
last K predictions can do: least squares on these very episodes (a bound, fitted on what it scores). The
table goes into docs/RESULTS.md.
"""

import numpy as np
from results import markdown_table, write_section
from tqdm import tqdm
from watch import Watch, watch_parser

from rtcn.eval.cross_robot import CrossRobotEvalConfig
from rtcn.eval.smoothing import smooth_path
from rtcn.robots import DEFAULT_ROBOTS
from rtcn.sim.lead import lead_path, resolve_lead
from rtcn.sim.live_filter import LIVE_NOISE_RATIO, filter_path
from rtcn.sim.replay import SimPool, replay_trajectory

SMOOTHING_HZ = CrossRobotEvalConfig.smoothing_hz
BOUND_TAPS = 12  # the linear bound's window of last predictions


def best_linear_causal(predicted: list[np.ndarray], targets: list[np.ndarray], taps: int) -> list[np.ndarray]:
    """Each frame's command as the least-squares linear combination of the last `taps` predictions (the window
    padded with the first one at the start; weights shared by the axes, summing to one) that best gives
    `targets`: the least command distance any linear causal filter of that window reaches on these paths."""

    def windows(path: np.ndarray) -> np.ndarray:  # (T, taps, D): frame t's last predictions, newest first
        padded = np.concatenate([np.repeat(path[:1], taps - 1, axis=0), path])
        return np.stack([padded[t : t + taps][::-1] for t in range(len(path))])

    # Relative to the newest prediction, so the weights (on the older ones) sum to one with it: (T, taps - 1, D).
    older = [w[:, 1:] - w[:, :1] for w in map(windows, predicted)]
    rows = [o.transpose(0, 2, 1).reshape(-1, taps - 1) for o in older]
    goals = [(t - p).reshape(-1) for p, t in zip(predicted, targets, strict=True)]
    weights, *_ = np.linalg.lstsq(np.concatenate(rows), np.concatenate(goals), rcond=None)
    return [p + (o * weights[None, :, None]).sum(axis=1) for p, o in zip(predicted, older, strict=True)]


def main() -> None:
    parser = watch_parser(__doc__, list(DEFAULT_ROBOTS))
    parser.add_argument("--ratios", type=float, nargs="+", default=[0.03, 0.1, 0.3, 1.0, 3.0, 10.0])
    args = parser.parse_args()
    watch = Watch.open(args)
    index, runner, reader, gripper, episodes = watch.index, watch.runner, watch.reader, watch.gripper, watch.episodes
    predicted, trues = [], []
    for episode in tqdm(episodes, desc="predict", unit="episode"):
        ep = reader.read(episode)
        images = {cam: ep.images[cam] for cam in runner.cameras if cam in ep.images}
        predicted.append(runner.predict_eef(images, camera_labels=ep.camera_labels))
        trues.append(np.asarray(ep.eef_pos, dtype=np.float64))
    leads = {target: resolve_lead(target, index.fps, None) for target in args.targets}
    pool = SimPool()

    def imitation_cm(commands: dict[str, list[np.ndarray]], lead: float | None) -> float:
        """Mean imitation error (cm) of every target replaying its commands (at `lead`; None: its own)."""
        errors = []
        for target, paths in commands.items():
            for path, true in zip(paths, trues, strict=True):
                held = np.full(len(path), gripper)
                achieved = replay_trajectory(
                    target, path, held, [], fps=index.fps, lead=leads[target] if lead is None else lead, pool=pool
                ).achieved
                errors.append(np.linalg.norm(achieved - true, axis=1))
        return float(np.concatenate(errors).mean() * 100)

    def command_cm(commands: dict[str, list[np.ndarray]]) -> float:
        """Mean distance (cm) of each target's commands to the recorded path its lead later."""
        errors = [
            np.linalg.norm(path - lead_path(true, leads[target]), axis=1)
            for target, paths in commands.items()
            for path, true in zip(paths, trues, strict=True)
        ]
        return float(np.concatenate(errors).mean() * 100)

    smoothed = [smooth_path(p, index.fps, SMOOTHING_HZ) for p in predicted]
    offline = {t: [lead_path(p, lead) for p in smoothed] for t, lead in leads.items()}
    rows_by_name = {
        f"offline zero-phase ({SMOOTHING_HZ:g} Hz low-pass of the whole path, led tau; non-causal)": (
            command_cm(offline),
            imitation_cm({t: smoothed for t in leads}, None),
        )
    }
    bound = {
        t: best_linear_causal(predicted, [lead_path(true, lead) for true in trues], BOUND_TAPS)
        for t, lead in leads.items()
    }
    rows_by_name[f"best linear causal filter of the last {BOUND_TAPS} predictions (a bound, see above)"] = (
        command_cm(bound),
        imitation_cm(bound, 0.0),
    )
    by_ratio = {}
    for ratio in tqdm(args.ratios, desc="noise ratios", unit="ratio"):
        live = {t: [filter_path(p, lead, ratio) for p in predicted] for t, lead in leads.items()}
        by_ratio[ratio] = (command_cm(live), imitation_cm(live, 0.0))
    best = min(by_ratio, key=lambda r: by_ratio[r][1])
    for ratio, values in by_ratio.items():
        mark = " (least imitation)" if ratio == best else ""
        mark += " (LIVE_NOISE_RATIO now)" if np.isclose(ratio, LIVE_NOISE_RATIO) else ""
        rows_by_name[f"live filter, noise ratio {ratio:g}{mark}"] = values
    zero_phase = next(iter(rows_by_name.values()))[1]
    header = ["command for robot B", "command to the path tau later (cm)", "imitation (cm)", "imitation / zero-phase"]
    rows = [[name, f"{c:.3f}", f"{i:.3f}", f"{i / zero_phase:.2f}x"] for name, (c, i) in rows_by_name.items()]
    dataset = watch.dataset_phrase()
    body = (
        f"Policy `{args.policy}`'s per-frame predictions of {len(episodes)} episode(s) of a dataset from "
        f"`rtcn collect` ({dataset}), each imitated by {', '.join(args.targets)} (unrendered replays, each "
        "target at its measured lead tau, `rtcn.sim.lead.CONTROLLER_LEAD_FRAMES`); errors against the recorded "
        "path, frames pooled.\n\n"
        + markdown_table(header, rows)
        + f"\n\nLeast imitation: noise ratio **{best:g}** ({by_ratio[best][1]:.3f} cm, "
        f"{by_ratio[best][1] / zero_phase:.2f}x the zero-phase path)."
    )
    write_section("Live filter fit", body)
    print(body)
    print(f"LIVE_NOISE_RATIO = {best:g}")


if __name__ == "__main__":
    main()
