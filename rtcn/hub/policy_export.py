"""`rtcn export-policy`: copy a trained tcn checkpoint into a standalone folder with its model card.

What `push-policy` would upload, written locally instead: the policy, its processors, train_config.json and
a README.md card that names the command that made it. rtcn ships its default policy this way
(rtcn/pretrained/), and a folder exported here loads with `load_tcn(folder)` or `rtcn eval --policy folder`.
"""

import shutil
from pathlib import Path

from rtcn.configs.hub import PolicyExportConfig
from rtcn.errors import RtcnError
from rtcn.hub.policy_card import PolicyCardConfig, build_policy_card
from rtcn.output_dir import replacing
from rtcn.runs.checkpoint import load_checkpoint

CARD_FILE = "README.md"


def export_policy(config: PolicyExportConfig) -> Path:
    """Write the checkpoint's files and its card into `config.out` (created, or replaced once they are all
    written: a failing export leaves an existing folder as it was); return it."""
    resolved, runner = load_checkpoint(config.checkpoint)
    out = Path(config.out)
    if out.exists() and not out.is_dir():
        raise RtcnError(f"--out {out} is a file; give a folder for the exported policy")
    if resolved.path.resolve().is_relative_to(out.resolve()):
        # Replacing `out` would delete the checkpoint it is to be exported from.
        raise RtcnError(f"--out {out} is or holds the checkpoint {resolved.path}; export into another folder")
    card = build_policy_card(
        runner.policy,
        resolved,
        PolicyCardConfig(
            repo_id=config.repo_id,
            metrics=config.metrics,
            unseen_metrics=config.unseen_metrics,
            recipe=config.recipe,
            folder=out,
        ),
    )
    with replacing(out):
        for path in resolved.path.iterdir():
            if path.is_file() and path.name != CARD_FILE:
                shutil.copy2(path, out / path.name)
        (out / CARD_FILE).write_text(str(card))
    return out
