"""`rtcn export-policy`: copy a trained tcn checkpoint into a standalone folder with its model card.

What `push-policy` would upload, written locally instead: the policy, its processors, train_config.json and
a README.md card that names the command that made it. rtcn ships its default policy this way
(rtcn/pretrained/), and a folder exported here loads with `load_tcn(folder)` or `rtcn eval --policy folder`.
"""

import shutil
from dataclasses import dataclass
from pathlib import Path

from rtcn.errors import RtcnError
from rtcn.hub.policy_card import PolicyCardConfig, build_policy_card
from rtcn.runs.checkpoint import load_checkpoint

CARD_FILE = "README.md"


@dataclass
class PolicyExportConfig:
    checkpoint: str  # local folder or Hub repo id: see rtcn.runs.checkpoint.resolve_checkpoint
    out: Path
    repo_id: str  # the name the card gives the policy (where it would be pushed)
    metrics: Path | None = None  # an `rtcn eval` metrics.json of this checkpoint, for the card
    recipe: str | None = None  # the command that made the checkpoint, shown on the card


def export_policy(config: PolicyExportConfig) -> Path:
    """Write the checkpoint's files and its card into `config.out` (created, or emptied first); return it."""
    resolved, runner = load_checkpoint(config.checkpoint)
    out = Path(config.out)
    if out.exists() and not out.is_dir():
        raise RtcnError(f"--out {out} is a file; give a folder for the exported policy")
    if out.resolve() == resolved.path.resolve():
        raise RtcnError(f"--out {out} is the checkpoint itself; export into another folder")
    card = build_policy_card(
        runner.policy,
        resolved,
        PolicyCardConfig(repo_id=config.repo_id, metrics=config.metrics, recipe=config.recipe, folder=out),
    )
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    for path in resolved.path.iterdir():
        if path.is_file() and path.name != CARD_FILE:
            shutil.copy2(path, out / path.name)
    (out / CARD_FILE).write_text(str(card))
    return out
