"""`rtcn export-policy`: a trained checkpoint copied into a standalone folder that loads, with its card."""

import numpy as np
import pytest

from rtcn.cli.main import main
from rtcn.errors import RtcnError
from rtcn.hub.policy_export import PolicyExportConfig, export_policy
from rtcn.policies.tcn.inference import load_tcn
from rtcn.runs.checkpoint import load_checkpoint
from rtcn.runs.train import run_training


def test_exported_policy_predicts_like_the_checkpoint_and_names_its_recipe(tiny_dataset, tmp_path):
    repo_id, root = tiny_dataset
    run = run_training(
        root,
        repo_id,
        tmp_path / "run",
        steps=2,
        batch_size=4,
        overrides=["--log_freq=1", "--num_workers=0"],
        quiet=True,
    )
    out = tmp_path / "exported"
    main(
        ["export-policy", "--checkpoint", str(run), "--out", str(out), "--repo-id", "user/tcn", "--recipe", "bash r.sh"]
    )
    card = (out / "README.md").read_text()
    assert "Made by `bash r.sh`" in card and "user/tcn" in card
    frames = np.random.default_rng(0).integers(0, 256, (3, 64, 64, 3), dtype=np.uint8)
    _, original = load_checkpoint(run)
    np.testing.assert_array_equal(load_tcn(out).predict_eef({"front": frames}), original.predict_eef({"front": frames}))

    with pytest.raises(RtcnError, match="is a file"):
        export_policy(PolicyExportConfig(checkpoint=str(run), out=out / "README.md", repo_id="user/tcn"))
