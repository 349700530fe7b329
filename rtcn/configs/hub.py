"""The Hub commands' settings: `rtcn push` and `rtcn card` (rtcn.hub.push, rtcn.hub.dataset_card),
`rtcn push-policy` and `rtcn export-policy` (rtcn.hub.policy_push, rtcn.hub.policy_export)."""

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class PushConfig:
    root: Path
    repo_id: str
    private: bool = False
    branch: str | None = None
    tags: list[str] = field(default_factory=list)
    license: str = "apache-2.0"
    allow_partial: bool = False  # publish a collection stopped early (fewer episodes than it asked for)


@dataclass
class CardConfig:
    """What the card states beyond the dataset's own figures."""

    repo_id: str
    license: str = "apache-2.0"
    tags: list[str] = field(default_factory=list)


@dataclass
class PolicyPushConfig:
    checkpoint: str  # local folder or Hub repo id: see rtcn.runs.checkpoint.resolve_checkpoint
    repo_id: str
    private: bool = False
    tags: list[str] = field(default_factory=list)
    license: str = "apache-2.0"
    metrics: Path | None = None
    unseen_metrics: Path | None = None  # an `rtcn eval` of arms it never trained on, the card's unseen-arm rows
    dataset_repo_id: str | None = None


@dataclass
class PolicyExportConfig:
    checkpoint: str  # local folder or Hub repo id: see rtcn.runs.checkpoint.resolve_checkpoint
    out: Path
    repo_id: str  # the name the card gives the policy (where it would be pushed)
    metrics: Path | None = None  # an `rtcn eval` metrics.json of this checkpoint, for the card
    unseen_metrics: Path | None = None  # an `rtcn eval` of arms it never trained on, the card's unseen-arm rows
    recipe: str | None = None  # the command that made the checkpoint, shown on the card
