"""`rtcn eval`'s settings (rtcn.eval.cross_robot.run_eval runs them)."""

from dataclasses import dataclass, field
from pathlib import Path

from rtcn.errors import check_choice
from rtcn.robots import DEFAULT_ROBOTS
from rtcn.sim.live_filter import LIVE_NOISE_RATIO, check_noise_ratio

# Which (source episode, target) pairs robot B's imitation is rendered for (its video and the source-vs-imitation
# alignment): `report`, the first evaluated episode of each source robot onto every target, what the report can
# show; `all`, every pair. Every other pair is replayed unrendered, the same physics: no cm number changes.
RENDER_REPORT, RENDER_ALL = "report", "all"
RENDER_CHOICES = (RENDER_REPORT, RENDER_ALL)


@dataclass
class CrossRobotEvalConfig:
    policy: str  # tcn checkpoint: local folder or Hub repo id (see rtcn.runs.checkpoint.resolve_checkpoint)
    out: Path
    root: Path | None = None  # LeRobot dataset written by `rtcn collect`; or give repo_id alone
    repo_id: str | None = None
    # Source episodes; default: those the policy did not train on (all, if it trained on every one).
    episodes: list[int] | None = None
    sources: list[str] | None = None  # source robots; default: every robot in the chosen episodes
    targets: list[str] = field(default_factory=lambda: list(DEFAULT_ROBOTS))  # robosuite's six
    baseline_policy: str | None = None  # supervised-only checkpoint (tcn_weight=0), local or Hub
    holdout_robot: str | None = None  # leave-one-robot-out: this robot is the only source
    # Low-pass cutoff (Hz) of the predicted path handed to robot B; 0 hands over the raw per-frame path.
    # The raw path is always evaluated too, as the `unsmoothed` baseline.
    smoothing_hz: float = 2.0
    # Frames ahead on its path every replay on robot B is commanded (rtcn.sim.lead); None: each target arm's
    # measured controller lag; 0: the path as it is (uncompensated).
    lead: float | None = None
    # The causal filter of the `causal` row (rtcn.sim.live_filter, as the rtcn_imitation env's --env.noise_ratio):
    # the per-frame path filtered from past frames only and led by its velocity, what lerobot-eval commands B.
    noise_ratio: float = LIVE_NOISE_RATIO
    device: str = "cpu"
    # Processes the source episodes are spread over (each with its own policy copy and simulators); None: one per
    # CPU core, at most rtcn.workers.AUTO_WORKERS; never more than the episodes. The numbers do not depend on it.
    workers: int | None = None
    # Continue the eval interrupted in `out`: measure only the steps its OUT/partial/ lacks (same settings).
    resume: bool = False
    # Leave out a source episode whose video does not decode (listed in metrics.json) instead of stopping.
    skip_bad_episodes: bool = False
    render: str = RENDER_REPORT  # of RENDER_CHOICES

    def validate(self) -> None:
        """One RtcnError for a bad choice, before the heavy libraries load or any dataset or checkpoint is read."""
        check_choice("--render", self.render, RENDER_CHOICES)
        check_noise_ratio(self.noise_ratio)
