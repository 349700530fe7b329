"""The Hub model card of a trained tcn checkpoint, rendered from what the checkpoint and its run left on disk.

Figures come from the checkpoint's config.json (the policy) and train_config.json (dataset, steps,
optimizer), the run's train.log (last logged losses) and, when given, an `rtcn eval` metrics.json
(held-out errors); a missing source leaves its section saying so, never a made-up number. What the card
says the model is follows from config.json too: the `tcn` policy type is an image-to-position regressor
whose time-contrastive term is optional, so the card (and its tags) mention that term only when the
checkpoint trained with it.
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from huggingface_hub import ModelCard, ModelCardData

from rtcn import __version__
from rtcn.data.features import camera_from_key
from rtcn.data.layout import collection_embodiment, collection_robots, read_collection
from rtcn.errors import RtcnError
from rtcn.eval.metrics_schema import MEAN_POSITION, SMOOTHED_BASELINES, UNSMOOTHED, ErrorStats, EvalMetrics
from rtcn.eval.smoothing import ORDER as SMOOTHING_ORDER
from rtcn.hub.cards import CITATIONS, render
from rtcn.policies.tcn import TCNPolicy
from rtcn.pretrained import PRETRAINED_DIR
from rtcn.runs.checkpoint import Checkpoint
from rtcn.runs.train_log import read_train_log

POLICY_TEMPLATE = "rtcn_policy.md"
POLICY_TAGS = ["lerobot", "robotics", "tcn", "rtcn", "robosuite"]
TCN_TAG = "time-contrastive-networks"  # only on a checkpoint that trained with the time-contrastive term


@dataclass
class PolicyCardConfig:
    repo_id: str
    license: str = "apache-2.0"
    tags: list[str] = field(default_factory=list)
    metrics: Path | None = None  # metrics.json written by `rtcn eval` for this checkpoint
    unseen_metrics: Path | None = None  # `rtcn eval` of arms outside its training set: the card's unseen-arm rows
    dataset_repo_id: str | None = None  # Hub dataset it trained on; default: train_config's dataset.repo_id
    recipe: str | None = None  # the command that made the checkpoint (collection to selection), if known
    # Where the card's policy lives when it is not pushed (`rtcn export-policy`): the snippet loads that
    # folder instead of downloading `repo_id`, which need not exist on the Hub.
    folder: Path | None = None


def policy_tags(policy: TCNPolicy, extra: list[str]) -> list[str]:
    """The card's tags: rtcn's, `time-contrastive-networks` only if the term had weight, then `extra`."""
    tags = POLICY_TAGS + ([TCN_TAG] if policy.config.uses_tcn_loss else [])
    return list(dict.fromkeys(tags + extra))


def training_summary(train_config: dict[str, Any], dataset_repo_id: str | None) -> dict[str, Any] | None:
    """The run's settings; `dataset_on_hub` is True only where the dataset is known to be on the Hub (named by
    the pusher, or read by lerobot-train without a local root), so the card never links a repo that is not.
    `arms` and `embodiment` come from the collection's own record when its root is still on disk, else None."""
    if not train_config:
        return None
    dataset = train_config["dataset"]
    collection = read_collection(Path(dataset["root"])) if dataset.get("root") else None
    return {
        "dataset": dataset_repo_id or dataset["repo_id"],
        "dataset_on_hub": dataset_repo_id is not None or dataset.get("root") is None,
        "steps": train_config["steps"],
        "batch_size": train_config["batch_size"],
        "seed": train_config["seed"],
        "optimizer": train_config["optimizer"]["type"],
        "lr": train_config["optimizer"]["lr"],
        "eval_split": dataset.get("eval_split", 0.0),
        "arms": collection_robots(collection, dataset["root"]) if collection else None,
        "embodiment": collection_embodiment(collection) if collection else None,
    }


def last_losses(checkpoint: Checkpoint) -> tuple[int | None, dict[str, float]]:
    """(step, {curve: value}) at the last step the run's train.log recorded, if the log is next to the run."""
    if checkpoint.train_log is None:
        return None, {}
    curves = read_train_log(checkpoint.train_log, checkpoint.log_freq)
    if not curves:
        return None, {}
    last_step = max(steps[-1] for steps, _ in curves.values())
    return last_step, {name: values[-1] for name, (steps, values) in curves.items() if steps[-1] == last_step}


@dataclass(frozen=True)
class ErrorRow:
    """One line of the card's error table: `stats` as the eval scored it, `raw` the same quantity before the
    low-pass where the eval measured that (the `unsmoothed` baseline), else None."""

    name: str
    stats: ErrorStats
    smoothed: bool
    raw: ErrorStats | None = None


def error_rows(metrics: EvalMetrics) -> list[ErrorRow]:
    """The overall table as card rows: the policy's prediction and imitation (smoothed when the eval smoothed,
    raw beside them), the floor (the true path: never smoothed) compensated for the controller lag and not,
    then each baseline but `unsmoothed`."""
    overall, smoothing = metrics.aggregate.overall, bool(metrics.config["smoothing_hz"])
    raw = overall.baselines.get(UNSMOOTHED)
    rows = [
        ErrorRow("prediction", overall.prediction_cm, smoothing, raw.prediction_cm if raw else None),
        ErrorRow("imitation", overall.imitation_cm, smoothing, raw.imitation_cm if raw else None),
        ErrorRow("floor", overall.floor_cm, False),
        ErrorRow("floor_uncompensated", overall.floor_uncompensated_cm, False),
    ]
    for name, baseline in overall.baselines.items():
        if name == UNSMOOTHED:
            continue
        smoothed = smoothing and name in SMOOTHED_BASELINES
        rows += [
            ErrorRow(f"{name}_prediction", baseline.prediction_cm, smoothed),
            ErrorRow(f"{name}_imitation", baseline.imitation_cm, smoothed),
        ]
    return [row for row in rows if row.stats is not None]


@dataclass(frozen=True)
class SourceRow:
    """One line of the card's per-arm table: the errors with `robot` as the watched arm (robot A), over every
    target; `raw_prediction` is the frame-by-frame prediction where the eval smoothed (else None)."""

    robot: str
    episodes: int
    prediction: ErrorStats
    raw_prediction: ErrorStats | None
    imitation: ErrorStats | None
    floor: ErrorStats | None


def source_rows(metrics: EvalMetrics) -> list[SourceRow]:
    """A row per source arm the eval watched, in the order it reported them."""
    counts = metrics.episodes_per_source()
    rows = []
    for robot, table in metrics.aggregate.by_source.items():
        raw = table.baselines.get(UNSMOOTHED)
        rows.append(
            SourceRow(
                robot,
                counts[robot],
                table.prediction_cm,
                raw.prediction_cm if raw else None,
                table.imitation_cm,
                table.floor_cm,
            )
        )
    return rows


def load_metrics(path: Path, flag: str) -> EvalMetrics:
    if not Path(path).is_file():
        raise RtcnError(f"{flag} {path} does not exist; pass the metrics.json `rtcn eval` wrote")
    return EvalMetrics.load(path)


def evaluation_summary(metrics_path: Path | None) -> dict[str, Any] | None:
    if metrics_path is None:
        return None
    metrics = load_metrics(metrics_path, "--metrics")
    evaluated, seen = metrics.evaluated_episodes, metrics.episodes_seen_in_training
    return {
        "dataset": metrics.dataset.repo_id,
        "episodes": len(evaluated),
        "held_out": len(evaluated) - len(seen),
        "smoothing_hz": metrics.config["smoothing_hz"],
        "fps": metrics.dataset.fps,
        "cameras": metrics.policy.cameras,
        "rows": error_rows(metrics),
        "sources": source_rows(metrics),
    }


def unseen_arm_summary(metrics_path: Path | None, trained_arms: list[str] | None) -> dict[str, Any] | None:
    """The card's rows for arms the policy never trained on. An eval that watched one of its training arms is
    refused, so the section cannot call a seen arm unseen."""
    if metrics_path is None:
        return None
    metrics = load_metrics(metrics_path, "--unseen-metrics")
    sources = source_rows(metrics)
    seen = [row.robot for row in sources if trained_arms and row.robot in trained_arms]
    if seen:
        raise RtcnError(
            f"--unseen-metrics {metrics_path} watched {', '.join(seen)}, which the policy trained on "
            f"({', '.join(trained_arms or [])}); pass an `rtcn eval` of arms outside its training set"
        )
    overall = metrics.aggregate.overall
    baseline = overall.baselines.get(MEAN_POSITION)
    return {
        "dataset": metrics.dataset.repo_id,
        "episodes": len(metrics.evaluated_episodes),
        "smoothing_hz": metrics.config["smoothing_hz"],
        "prediction": overall.prediction_cm,
        "mean_position": baseline.prediction_cm if baseline else None,
        "sources": sources,
    }


def load_location(config: PolicyCardConfig) -> dict[str, str]:
    """How the card's snippet reaches the policy: the Hub repo when pushed; an exported folder inside rtcn's
    package as `PRETRAINED_DIR / name` (it moves with the install); any other folder by its path."""
    if config.folder is None:
        return {
            "imports": "from huggingface_hub import snapshot_download",
            "path": f'snapshot_download("{config.repo_id}")',
            "where": None,
        }
    folder = Path(config.folder).resolve()
    if folder.is_relative_to(PRETRAINED_DIR.resolve()):
        relative = folder.relative_to(PRETRAINED_DIR.resolve()).as_posix()
        return {
            "imports": "from rtcn.pretrained import PRETRAINED_DIR",
            "path": f'PRETRAINED_DIR / "{relative}"',
            "where": f"`rtcn/pretrained/{relative}` of the rtcn package",
        }
    return {"imports": "", "path": f'"{config.folder}"', "where": f"`{config.folder}`"}


def build_policy_card(policy: TCNPolicy, checkpoint: Checkpoint, config: PolicyCardConfig) -> ModelCard:
    training = training_summary(checkpoint.train_config, config.dataset_repo_id)
    losses_step, losses = last_losses(checkpoint)
    card_data = ModelCardData(
        license=config.license,
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=policy_tags(policy, config.tags),
        model_name=policy.config.type,
        datasets=[training["dataset"]] if training and training["dataset_on_hub"] else None,
    )
    text = render(
        POLICY_TEMPLATE,
        card_data=card_data.to_yaml(),
        repo_id=config.repo_id,
        rtcn_version=__version__,
        policy=policy.config,
        targets=policy.config.target_keys,
        # (height, width) of each camera as recorded; the policy resizes to policy.image_size unless it is 0.
        cameras={camera_from_key(key): tuple(ft.shape[1:]) for key, ft in policy.config.image_features.items()},
        n_parameters=sum(p.numel() for p in policy.parameters()),
        training=training,
        losses=losses,
        losses_step=losses_step,
        evaluation=evaluation_summary(config.metrics),
        unseen=unseen_arm_summary(config.unseen_metrics, training["arms"] if training else None),
        smoothing_order=SMOOTHING_ORDER,
        location=load_location(config),
        recipe=config.recipe,
        citations=CITATIONS,
    )
    return ModelCard(text)
