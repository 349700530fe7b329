"""The Hub model card of a trained tcn checkpoint, rendered from what the checkpoint and its run left on disk.

Figures come from the checkpoint's config.json (the policy) and train_config.json (dataset, steps,
optimizer), the run's train.log (last logged losses) and, when given, an `rtcn eval` metrics.json
(held-out errors); a missing source leaves its section saying so, never a made-up number.
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from huggingface_hub import ModelCard, ModelCardData

from rtcn import __version__
from rtcn.data.features import camera_from_key
from rtcn.errors import RtcnError
from rtcn.eval.metrics_schema import EvalMetrics
from rtcn.hub.cards import CITATIONS, render
from rtcn.policies.tcn import TCNPolicy
from rtcn.runs.checkpoint import Checkpoint
from rtcn.runs.train_log import read_train_log

POLICY_TEMPLATE = "rtcn_policy.md"
POLICY_TAGS = ["lerobot", "robotics", "tcn", "rtcn", "time-contrastive-networks", "robosuite"]


@dataclass
class PolicyCardConfig:
    repo_id: str
    license: str = "apache-2.0"
    tags: list[str] = field(default_factory=list)
    metrics: Path | None = None  # metrics.json written by `rtcn eval` for this checkpoint
    dataset_repo_id: str | None = None  # Hub dataset it trained on; default: train_config's dataset.repo_id
    recipe: str | None = None  # the command that made the checkpoint (collection to selection), if known


def training_summary(train_config: dict[str, Any], dataset_repo_id: str | None) -> dict[str, Any] | None:
    if not train_config:
        return None
    return {
        "dataset": dataset_repo_id or train_config["dataset"]["repo_id"],
        "steps": train_config["steps"],
        "batch_size": train_config["batch_size"],
        "seed": train_config["seed"],
        "optimizer": train_config["optimizer"]["type"],
        "lr": train_config["optimizer"]["lr"],
        "eval_split": train_config["dataset"].get("eval_split", 0.0),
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


def evaluation_summary(metrics_path: Path | None) -> dict[str, Any] | None:
    if metrics_path is None:
        return None
    if not Path(metrics_path).is_file():
        raise RtcnError(f"--metrics {metrics_path} does not exist; pass the metrics.json `rtcn eval` wrote")
    metrics = EvalMetrics.load(metrics_path)
    evaluated, seen = metrics.evaluated_episodes, metrics.episodes_seen_in_training
    flat = metrics.aggregate.overall.flat()  # prediction, imitation, floor, then each baseline's
    errors = {key.removesuffix("_cm"): stats for key, stats in flat.items() if stats is not None}
    return {"episodes": len(evaluated), "held_out": len(evaluated) - len(seen), "errors": errors}


def build_policy_card(policy: TCNPolicy, checkpoint: Checkpoint, config: PolicyCardConfig) -> ModelCard:
    training = training_summary(checkpoint.train_config, config.dataset_repo_id)
    losses_step, losses = last_losses(checkpoint)
    card_data = ModelCardData(
        license=config.license,
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=list(dict.fromkeys(POLICY_TAGS + config.tags)),
        model_name=policy.config.type,
        datasets=[training["dataset"]] if training else None,
    )
    text = render(
        POLICY_TEMPLATE,
        card_data=card_data.to_yaml(),
        repo_id=config.repo_id,
        rtcn_version=__version__,
        policy=policy.config,
        targets=policy.config.target_keys,
        cameras={camera_from_key(key): ft.shape for key, ft in policy.config.image_features.items()},
        n_parameters=sum(p.numel() for p in policy.parameters()),
        training=training,
        losses=losses,
        losses_step=losses_step,
        evaluation=evaluation_summary(config.metrics),
        recipe=config.recipe,
        citations=CITATIONS,
    )
    return ModelCard(text)
