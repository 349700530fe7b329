"""Cross-robot imitation eval: watch robot A's episode, predict its end-effector path, replay it on robot B.

For every evaluated source episode and target robot this measures, in cm, the prediction error (predicted
vs A's true path), the imitation error (B's achieved path vs A's true path) and the floor (B replaying
A's true path), plus the same for the baselines; and the embedding alignment between A's video and B's
replay video, and between two cameras of one episode. `run_eval` writes metrics.json and the report.
"""

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from rtcn.data.episodes import Episode, load_episode
from rtcn.data.features import EEF_POS
from rtcn.data.index import DatasetIndex, check_robots, read_index
from rtcn.errors import RtcnError
from rtcn.eval.artifacts import write_artifacts
from rtcn.eval.embedding_metrics import alignment_stats
from rtcn.eval.smoothing import smooth_path
from rtcn.metrics import error_stats_cm
from rtcn.robots import ROBOTS
from rtcn.runs.checkpoint import load_checkpoint, training_episodes
from rtcn.sim.replay import ReplayResult, replay_trajectory

MEAN_POSITION = "mean_position"
SUPERVISED = "supervised"
UNSMOOTHED = "unsmoothed"  # the policy's frame-by-frame path, before smoothing
METRICS_FILE = "metrics.json"


@dataclass
class CrossRobotEvalConfig:
    policy: str  # tcn checkpoint: local folder or Hub repo id (see rtcn.runs.checkpoint.resolve_checkpoint)
    out: Path
    root: Path | None = None  # LeRobot dataset written by `rtcn collect`; or give repo_id alone
    repo_id: str | None = None
    # Source episodes; default: those the policy did not train on (all, if it trained on every one).
    episodes: list[int] | None = None
    sources: list[str] | None = None  # source robots; default: every robot in the chosen episodes
    targets: list[str] = field(default_factory=lambda: list(ROBOTS))
    baseline_policy: str | None = None  # supervised-only checkpoint (tcn_weight=0), local or Hub
    holdout_robot: str | None = None  # leave-one-robot-out: this robot is the only source
    # Low-pass cutoff (Hz) of the predicted path handed to robot B; 0 hands over the raw per-frame path.
    # The raw path is always evaluated too, as the `unsmoothed` baseline.
    smoothing_hz: float = 2.0
    device: str = "cpu"


def source_robots(cfg: CrossRobotEvalConfig) -> list[str]:
    """The robots to watch, after checking every robot name the user gave (targets too)."""
    check_robots(cfg.targets)
    if cfg.holdout_robot is not None:
        return check_robots([cfg.holdout_robot])
    return check_robots(cfg.sources) if cfg.sources else list(ROBOTS)


def choose_episodes(cfg: CrossRobotEvalConfig, index: DatasetIndex, trained: set[int]) -> list[int]:
    """The source episodes to evaluate: the given ones, else the held-out ones, else all; of the sources."""
    sources = source_robots(cfg)
    if cfg.episodes:
        candidates = index.check_episodes(list(cfg.episodes))
    else:
        held_out = [ep for ep in range(len(index.robots)) if ep not in trained]
        candidates = held_out or list(range(len(index.robots)))
    episodes = [ep for ep in candidates if index.robots[ep] in sources]
    if not episodes:
        present = sorted(set(index.robots[ep] for ep in candidates))
        raise RtcnError(
            f"no episodes of source robot(s) {', '.join(sources)} among episodes {candidates}; "
            f"their robots: {', '.join(present)}"
        )
    return episodes


class PathErrors:
    """Per-frame errors tagged (kind, source, target), so aggregates pool frames rather than average means."""

    def __init__(self) -> None:
        self._entries: list[tuple[str, str, str | None, np.ndarray, np.ndarray]] = []

    def add(
        self, kind: str, source: str, target: str | None, achieved: np.ndarray, reference: np.ndarray
    ) -> dict[str, float]:
        self._entries.append((kind, source, target, achieved, reference))
        return error_stats_cm(achieved, reference)

    def pooled(self, kind: str, source: str | None = None, target: str | None = None) -> dict[str, float] | None:
        """Stats over every entry of `kind` matching `source` and `target` (None matches any)."""
        picked = [
            (a, r) for k, s, t, a, r in self._entries if k == kind and source in (None, s) and target in (None, t)
        ]
        if not picked:
            return None
        return error_stats_cm(np.concatenate([a for a, _ in picked]), np.concatenate([r for _, r in picked]))


def _mean_alignment(records: list[dict[str, float]]) -> dict[str, float] | None:
    if not records:
        return None
    return {k: float(np.mean([r[k] for r in records])) for k in records[0]}


@dataclass
class EpisodeResult:
    """Arrays one source episode produced, kept for the figures (metrics.json gets only the numbers)."""

    episode: Episode
    predicted: np.ndarray
    embeddings: dict[str, np.ndarray]
    imitations: dict[str, ReplayResult] = field(default_factory=dict)  # target robot -> its imitation


def evaluate(cfg: CrossRobotEvalConfig) -> tuple[dict, EpisodeResult]:
    """Run every (source episode, target robot) pair; return metrics.json's content and the first episode's
    arrays (the report's sample; the others are dropped as they go, to bound memory)."""
    index = read_index(cfg.root, cfg.repo_id)
    source_robots(cfg)  # bad robot names fail before the slow checkpoint load
    main, runner = load_checkpoint(cfg.policy, cfg.device)
    baseline, baseline_runner = (
        load_checkpoint(cfg.baseline_policy, cfg.device) if cfg.baseline_policy else (None, None)
    )
    # Episodes seen in training count only on the dataset the policy trained on (a shipped checkpoint
    # evaluated on freshly collected episodes has seen none of them).
    trained_on = main.train_config.get("dataset", {}) if main.train_config else {}
    trained = training_episodes(trained_on, index) if trained_on.get("repo_id") == index.repo_id else set()
    episodes = choose_episodes(cfg, index, trained)
    cameras = [cam for cam in runner.cameras if cam in index.cameras]
    if not cameras:
        raise RtcnError(
            f"the policy reads cameras {', '.join(runner.cameras)}; the dataset has {', '.join(index.cameras)}"
        )
    gripper_cmd = float(runner.policy.config.held_gripper)

    sample: EpisodeResult | None = None

    def replay(robot: str, path: np.ndarray, render: bool) -> ReplayResult:
        """Robot B follows `path` as `rtcn replay` does, with the policy's held gripper command."""
        gripper = np.full(len(path), gripper_cmd)
        return replay_trajectory(robot, path, gripper, cameras if render else [], index.image_size, fps=index.fps)

    mean_position = _training_mean_position(index, trained or set(range(len(index.robots))))

    errors = PathErrors()
    episode_records, pair_records = [], []
    align_pairs: dict[tuple, list[dict[str, float]]] = {}
    progress = tqdm(total=len(episodes) * len(cfg.targets), desc="eval (episode x target)", unit="pair")
    for ep_index in episodes:
        ep = load_episode(index.root, ep_index, repo_id=index.repo_id)
        source, true = ep.robot, np.asarray(ep.eef_pos, dtype=np.float64)
        images = {cam: ep.images[cam] for cam in cameras}
        raw = runner.predict_eef(images)
        predicted = smooth_path(raw, index.fps, cfg.smoothing_hz)
        predictions = {MEAN_POSITION: np.broadcast_to(mean_position, true.shape)}
        if cfg.smoothing_hz:
            predictions[UNSMOOTHED] = raw
        if baseline is not None:
            # Smoothed like the policy's path, so the two compare on equal terms.
            predictions[SUPERVISED] = smooth_path(baseline_runner.predict_eef(images), index.fps, cfg.smoothing_hz)
        embeddings = {cam: runner.embed(ep.images[cam], cam) for cam in cameras}
        record = {
            "episode": ep_index,
            "robot": source,
            "frames": len(true),
            "seen_in_training": ep_index in trained,
            "prediction_cm": errors.add("prediction", source, None, predicted, true),
            "baselines": {
                name: {"prediction_cm": errors.add(f"{name}/prediction", source, None, path, true)}
                for name, path in predictions.items()
            },
        }
        if len(cameras) >= 2:
            cross = alignment_stats(embeddings[cameras[0]], embeddings[cameras[1]])
            record["embedding"] = {f"{cameras[0]}_vs_{cameras[1]}": cross}
            align_pairs.setdefault(("cross_view",), []).append(cross)
        episode_records.append(record)
        if sample is None:
            sample = EpisodeResult(episode=ep, predicted=predicted, embeddings=embeddings)

        for target in cfg.targets:
            imitation = replay(target, predicted, render=True)
            floor = replay(target, true, render=False)
            alignment = {
                cam: alignment_stats(embeddings[cam], runner.embed(imitation.images[cam], cam)) for cam in cameras
            }
            mean_align = _mean_alignment(list(alignment.values()))
            align_pairs.setdefault(("imitation", source, target), []).append(mean_align)
            pair = {
                "episode": ep_index,
                "source": source,
                "target": target,
                "imitation_cm": errors.add("imitation", source, target, imitation.achieved, true),
                "floor_cm": errors.add("floor", source, target, floor.achieved, true),
                "baselines": {},
                "embedding": {"source_vs_imitation": {**alignment, "mean": mean_align}},
            }
            for name, path in predictions.items():
                achieved = replay(target, path, render=False).achieved
                pair["baselines"][name] = {
                    "imitation_cm": errors.add(f"{name}/imitation", source, target, achieved, true)
                }
            pair_records.append(pair)
            if sample.episode is ep:
                sample.imitations[target] = imitation
            progress.update()
    progress.close()

    sources = sorted({index.robots[ep] for ep in episodes}, key=ROBOTS.index)
    metrics = {
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()},
        "dataset": {
            "root": str(index.root),
            "repo_id": index.repo_id,
            "fps": index.fps,
            "cameras": list(index.cameras),
            "episodes": len(index.robots),
            "episode_robots": list(index.robots),
        },
        "policy": {
            "path": str(main.path),
            "step": main.step,  # the training step of the evaluated checkpoint (None: unknown, e.g. a Hub copy)
            "selected_by": main.selected_by,  # "best_checkpoint.json", "checkpoints/last" or "given"
            "cameras": cameras,
            "held_gripper": gripper_cmd,
            "train_log": None if main.train_log is None else str(main.train_log),
            "log_freq": main.log_freq,
        },
        "baseline_policy": None if baseline is None else str(baseline.path),
        "evaluated_episodes": episodes,
        "episodes_seen_in_training": sorted(set(episodes) & trained),
        "mean_position_m": mean_position.tolist(),
        "episodes": episode_records,
        "pairs": pair_records,
        "aggregate": _aggregate(errors, align_pairs, sources, cfg.targets, list(predictions)),
    }
    if cfg.holdout_robot is not None:
        metrics["holdout"] = {
            "robot": cfg.holdout_robot,
            "robot_seen_in_training": any(index.robots[ep] == cfg.holdout_robot for ep in trained),
        }
    return metrics, sample


def run_eval(cfg: CrossRobotEvalConfig) -> dict:
    """`rtcn eval`: evaluate, then write OUT/metrics.json, the figures, the videos and report.md/.html."""
    out = Path(cfg.out)
    metrics, sample = evaluate(cfg)
    out.mkdir(parents=True, exist_ok=True)
    metrics["outputs"] = write_artifacts(metrics, sample, out)
    (out / METRICS_FILE).write_text(json.dumps(metrics, indent=2))
    return metrics


def _aggregate(
    errors: PathErrors, align: dict[tuple, list], sources: list[str], targets: list[str], baselines: list[str]
) -> dict:
    """Pooled-frame stats overall, per source robot and per (source, target) pair, plus the error matrices."""
    kinds = ["prediction", "imitation", "floor"]
    kinds += [f"{b}/{k}" for b in baselines for k in ("prediction", "imitation")]

    def table(source: str | None = None, target: str | None = None) -> dict:
        return {f"{k.replace('/', '_')}_cm": errors.pooled(k, source, target) for k in kinds}

    overall = table()
    overall["imitation_over_floor"] = overall["imitation_cm"]["mean"] / max(overall["floor_cm"]["mean"], 1e-9)
    imitations = [r for key, records in align.items() if key[0] == "imitation" for r in records]
    return {
        "overall": overall,
        "by_source": {s: table(s) for s in sources},
        "by_pair": {
            f"{s}->{t}": {
                **{k: v for k, v in table(s, t).items() if "prediction" not in k},
                "embedding": _mean_alignment(align.get(("imitation", s, t), [])),
            }
            for s in sources
            for t in targets
        },
        "matrix": {
            "sources": sources,
            "targets": targets,
            **{
                f"{k.replace('/', '_')}_mean_cm": [
                    [(errors.pooled(k, s, t) or {}).get("mean") for t in targets] for s in sources
                ]
                for k in kinds
                if "prediction" not in k
            },
        },
        "embedding": {
            "source_vs_imitation": _mean_alignment(imitations),
            "cross_view": _mean_alignment(align.get(("cross_view",), [])),
        },
    }


def _training_mean_position(index: DatasetIndex, episodes: set[int]) -> np.ndarray:
    """The mean-position baseline's one prediction: the average end-effector position over training frames."""
    from lerobot.datasets import LeRobotDataset

    table = LeRobotDataset(index.repo_id, root=index.root).hf_dataset.with_format("numpy")
    columns = table.select_columns([EEF_POS, "episode_index"])[:]
    keep = np.isin(columns["episode_index"], sorted(episodes))
    return np.asarray(columns[EEF_POS], dtype=np.float64)[keep].mean(axis=0)
