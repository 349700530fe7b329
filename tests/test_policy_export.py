"""`rtcn export-policy`: a trained checkpoint copied into a standalone folder that loads, with its card."""

import dataclasses
import json
import shutil

import numpy as np
import pytest
from huggingface_hub import ModelCard

from rtcn.cli.main import main
from rtcn.data.episodes import load_episode
from rtcn.data.features import EXTRINSICS, INTRINSICS, camera_label_key
from rtcn.data.layout import COLLECTION_PATH, read_collection
from rtcn.errors import RtcnError
from rtcn.hub.policy_card import (
    TCN_TAG,
    PolicyCardConfig,
    build_policy_card,
    load_location,
    policy_tags,
    training_summary,
)
from rtcn.hub.policy_export import PolicyExportConfig, export_policy
from rtcn.policies.tcn import TCNPolicy
from rtcn.policies.tcn.inference import load_tcn
from rtcn.pretrained import DEFAULT_POLICY, PRETRAINED_DIR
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
    # The training arms come from the collection's own record (meta/rtcn_collection.json of the run's root).
    assert f"| Arms | {', '.join(read_collection(root)['robots'])} |" in card
    frames = np.random.default_rng(0).integers(0, 256, (3, 64, 64, 3), dtype=np.uint8)
    _, original = load_checkpoint(run)
    np.testing.assert_array_equal(load_tcn(out).predict_eef({"front": frames}), original.predict_eef({"front": frames}))

    with pytest.raises(RtcnError, match="is a file"):
        export_policy(PolicyExportConfig(checkpoint=str(run), out=out / "README.md", repo_id="user/tcn"))


def test_card_names_the_training_arms_only_while_the_collection_is_on_disk(tiny_dataset, tmp_path):
    """Arms and embodiment are read from the training root's collection record; a root that has moved (or a Hub
    dataset) leaves them unstated rather than guessed."""
    repo_id, root = tiny_dataset
    train_config = {
        "dataset": {"repo_id": repo_id, "root": str(root), "eval_split": 0.1},
        "steps": 2,
        "batch_size": 4,
        "seed": 0,
        "optimizer": {"type": "adamw", "lr": 1e-3},
    }
    summary = training_summary(train_config, None)
    assert summary["arms"] == read_collection(root)["robots"] and summary["embodiment"] == "own"
    train_config["dataset"]["root"] = str(tmp_path / "moved")
    assert training_summary(train_config, None)["arms"] is None
    # A record edited by hand without its arms: one line naming the file, not a KeyError.
    edited = tmp_path / "edited"
    (edited / "meta").mkdir(parents=True)
    record = read_collection(root)
    del record["robots"]
    (edited / COLLECTION_PATH).write_text(json.dumps(record))
    train_config["dataset"]["root"] = str(edited)
    with pytest.raises(RtcnError, match=rf"{edited / COLLECTION_PATH} lacks 'robots'"):
        training_summary(train_config, None)


def _snippet(card: str) -> str:
    """The card's python usage block."""
    return card.split("```python\n", 1)[1].split("```", 1)[0]


def test_card_of_the_shipped_policy_says_what_it_is(tiny_dataset, tmp_path):
    """The card follows config.json: a regressor whose time-contrastive weight is 0 gets neither the TCN tag nor
    the TCN description; image sizes are the ones the model reads; no link to a repo that is not on the Hub;
    the snippet runs as written and feeds every camera the policy trained on."""
    _, runner = load_checkpoint(str(DEFAULT_POLICY))
    config = runner.policy.config
    assert config.tcn_weight == 0  # the shipped policy is the regression-only run
    out = tmp_path / "pretrained" / "tcn_6arms"
    export_policy(PolicyExportConfig(checkpoint=str(DEFAULT_POLICY), out=out, repo_id="rtcn/tcn_6arms"))
    card = ModelCard.load(out / "README.md")
    assert TCN_TAG not in card.data.tags and "tcn" in card.data.tags
    assert "It trained on the regression term alone" in card.text and "Time-contrastive term | not used" in card.text
    assert "a [Time-Contrastive Network]" not in card.text
    recorded = config.image_features["observation.images.front"].shape[1]
    assert f"front (recorded {recorded}x{recorded})" in card.text
    assert f"resizes every frame to {config.image_size}x{config.image_size}" in card.text
    assert recorded != config.image_size  # the card must not give the recorded size as the model's input
    assert card.data.datasets is None and "huggingface.co/datasets" not in card.text  # trained on a local root
    assert "snapshot_download" not in card.text and 'from_pretrained("rtcn/tcn_6arms")' not in card.text

    frames = np.random.default_rng(0).integers(0, 256, (4, 32, 32, 3), dtype=np.uint8)
    scope = {f"{cam}_frames": frames for cam in runner.cameras}  # what the snippet names each camera's frames
    # A keypoint reader's snippet also names each camera's intrinsics and extrinsics: a recorded episode's.
    labels = load_episode(tiny_dataset[1], 0, tiny_dataset[0]).camera_labels if runner.reads_keypoints else {}
    recorded = {key: values[:4] for key, values in labels.items() if key.endswith((INTRINSICS, EXTRINSICS))}
    # The tiny dataset films front and side; a camera it lacks takes front's calibration (the check is that the
    # snippet computes what predict_eef does from the same inputs, whatever the calibration).
    cameras = {
        camera_label_key(cam, label): recorded.get(
            camera_label_key(cam, label), recorded[camera_label_key("front", label)]
        )
        for cam in (runner.cameras if runner.reads_keypoints else [])
        for label in (INTRINSICS, EXTRINSICS)
    }
    scope |= {f"{key.split('.')[2]}_{key.split('.')[3]}": values for key, values in cameras.items()}
    exec(_snippet(card.text), scope)  # the card's own code, as a reader runs it
    expected = runner.predict_eef({cam: frames for cam in runner.cameras}, camera_labels=cameras)
    np.testing.assert_array_equal(scope["eef_xyz"], expected)


def test_card_of_an_in_package_folder_loads_it_from_the_package():
    location = load_location(PolicyCardConfig(repo_id="rtcn/tcn_6arms", folder=DEFAULT_POLICY))
    assert location["path"] == 'PRETRAINED_DIR / "tcn_6arms"'
    assert "`rtcn/pretrained/tcn_6arms`" in location["where"]
    assert eval(location["path"], {"PRETRAINED_DIR": PRETRAINED_DIR}) == DEFAULT_POLICY


def test_card_tags_and_describes_the_time_contrastive_term_only_when_it_trained_with_one(tmp_path):
    resolved, runner = load_checkpoint(str(DEFAULT_POLICY))
    config = dataclasses.replace(runner.policy.config, tcn_weight=0.4, tcn_loss="triplet")
    assert TCN_TAG in policy_tags(TCNPolicy(config), [])
    assert TCN_TAG not in policy_tags(runner.policy, [])
    card = build_policy_card(TCNPolicy(config), resolved, PolicyCardConfig(repo_id="u/tcn", folder=tmp_path))
    assert "It trained with the optional time-contrastive term" in card.text
    assert "`triplet`, weight 0.4, beside the regression term's weight 1.0" in card.text
    assert TCN_TAG in card.data.tags


def test_export_into_the_folder_holding_the_checkpoint_is_refused_and_deletes_nothing(tmp_path, capsys):
    """Replacing --out there would delete the checkpoint being exported: exit 2, the run folder as it was."""
    run = tmp_path / "run"
    shutil.copytree(DEFAULT_POLICY, run / "pretrained_model")
    before = {str(f): f.stat().st_mtime_ns for f in run.rglob("*")}
    argv = ["export-policy", "--checkpoint", str(run / "pretrained_model"), "--out", str(run), "--repo-id", "u/tcn"]
    assert main(argv) == 2
    assert "is or holds the checkpoint" in capsys.readouterr().err
    assert {str(f): f.stat().st_mtime_ns for f in run.rglob("*")} == before
    load_tcn(run / "pretrained_model")  # still a loadable checkpoint
