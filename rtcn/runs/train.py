"""The lerobot-train invocation for the tcn policy, shared by the demo, the recipes and the tests."""

import shlex
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rtcn.configs.train import LOSSES
from rtcn.errors import RtcnError, check_choice, check_positive
from rtcn.runs.checkpoint import LOG_FILE

SEED_TCN_WEIGHT = 0.4  # the seed paper's weight of the time-contrastive term


@dataclass(frozen=True)
class TrainJob:
    """One lerobot-train run of the tcn policy on CPU, offline: what `train_command` and `run_training` take.

    `loss` None keeps the policy's default objective (TCNConfig); "supervised" sets tcn_weight 0.
    `overrides`: extra `--key=value` flags, placed last so they win over rtcn's own. `policy_path`: start from
    that saved policy's config and weights instead of a new one.
    """

    dataset_root: str | Path
    repo_id: str
    output_dir: str | Path
    steps: int = 200
    batch_size: int = 8
    loss: str | None = None
    overrides: Sequence[str] = ()
    policy_path: str | Path | None = None  # fine-tune this saved policy (lerobot-train's --policy.path)

    def __post_init__(self) -> None:
        if self.loss is not None:
            check_choice("loss", self.loss, LOSSES)
        check_positive("steps", self.steps)
        check_positive("batch_size", self.batch_size)

    def command(self) -> list[str]:
        """argv of `lerobot-train`."""
        # A named TCN loss turns the term on at the seed's weight (the policy's default weight is 0: regression
        # alone); a later --policy.tcn_weight in `overrides` still wins.
        tcn_flags = [f"--policy.tcn_loss={self.loss}", f"--policy.tcn_weight={SEED_TCN_WEIGHT}"]
        loss_flags = {None: [], "supervised": ["--policy.tcn_weight=0"]}.get(self.loss, tcn_flags)
        # A saved policy names its own type; the plugin (plugins/lerobot_policy_tcn) registers it with LeRobot.
        policy = ["--policy.discover_packages_path=rtcn", "--policy.type=tcn"]
        if self.policy_path is not None:
            policy = [f"--policy.path={self.policy_path}"]
        return [
            "lerobot-train",
            *policy,
            f"--dataset.repo_id={self.repo_id}",
            f"--dataset.root={self.dataset_root}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            f"--steps={self.steps}",
            f"--batch_size={self.batch_size}",
            f"--output_dir={self.output_dir}",
            *loss_flags,
            *self.overrides,
        ]


def train_command(*args: Any, **kwargs: Any) -> list[str]:
    """argv of `lerobot-train` for `TrainJob(*args, **kwargs)` (dataset_root, repo_id, output_dir, steps, ...)."""
    return TrainJob(*args, **kwargs).command()


def run_training(*args: Any, quiet: bool = False, **kwargs: Any) -> Path:
    """Run `TrainJob(*args, **kwargs)` in a subprocess; return its output_dir (checkpoints/ and train.log).

    A subprocess keeps LeRobot's global logging and plugin registration out of the caller. Its output is
    echoed (unless `quiet`) and saved to `<output_dir>/train.log`, which rtcn.runs.train_log parses.
    """
    job = TrainJob(*args, **kwargs)
    output_dir = Path(job.output_dir)
    if output_dir.exists():
        raise RtcnError(f"output_dir {output_dir} already exists; lerobot-train refuses to overwrite it")
    argv = job.command()
    cmd = [sys.executable, "-m", "lerobot.scripts.lerobot_train", *argv[1:]]
    lines = []
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) as proc:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if not quiet:
                print(line, end="", flush=True)
    log = f"$ {shlex.join(argv)}\n" + "".join(lines)  # the stock command first, to rerun it as it was
    if output_dir.is_dir():
        (output_dir / LOG_FILE).write_text(log)
    if proc.returncode != 0:
        tail = "".join(lines[-15:])
        raise RtcnError(f"lerobot-train failed (exit {proc.returncode}): {' '.join(argv)}\n{tail}")
    return output_dir
