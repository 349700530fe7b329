"""Pre/post-processing of the `tcn` policy: LeRobot's default pipelines (normalise targets, device moves)."""

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from .configuration_tcn import TCNConfig


def make_tcn_pre_post_processors(
    config: TCNConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Rename -> batch -> device -> normalise in; un-normalise (identity for the action) -> cpu out."""
    return make_default_pre_post_processors(config, dataset_stats, normalizer_device=config.device)
