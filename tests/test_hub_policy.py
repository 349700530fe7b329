"""`rtcn push-policy` against the local Hub stand-in, on a checkpoint that lerobot-train really wrote.

The Hub is unreachable from these machines: `HubStandIn` (tests/conftest.py) replaces the HTTP
client at its boundary and writes the uploads into a folder laid out as the Hub repo, from which
`TCNPolicy.from_pretrained(repo_id)` then downloads through the same stand-in.
"""

import json
from pathlib import Path

import httpx
import numpy as np
import pytest
import torch
from huggingface_hub import ModelCard

from rtcn.cli.main import main
from rtcn.errors import RtcnError
from rtcn.eval.metrics_schema import EvalMetrics
from rtcn.hub import PolicyPushConfig, PushConfig, push_dataset, push_policy
from rtcn.hub.policy_card import TCN_TAG
from rtcn.hub.policy_export import PolicyExportConfig, export_policy
from rtcn.policies.tcn import TCNPolicy
from rtcn.policies.tcn.inference import load_tcn
from rtcn.runs.checkpoint import resolve_checkpoint

REPO_ID = "alice/rtcn_tcn"
DATASET_ID = "alice/rtcn_tiny"
STEPS = 2  # the shared tiny_run's (conftest)


@pytest.fixture(scope="module")
def run_dir(tiny_run) -> Path:
    return tiny_run


@pytest.fixture(scope="module")
def eval_metrics(run_dir: Path, tiny_dataset, tmp_path_factory) -> Path:
    """The metrics.json a real `rtcn eval` of the run wrote (two source episodes, one target)."""
    out = tmp_path_factory.mktemp("card_eval") / "eval"
    argv = ["eval", "--policy", str(run_dir), "--root", str(tiny_dataset[1]), "--out", str(out)]
    assert main([*argv, "--episodes", "0", "1", "--targets", "Panda", "--workers", "1"]) == 0  # smoothed at 2 Hz
    return out / "metrics.json"


def test_push_policy_round_trips(hub, run_dir: Path, tiny_dataset, eval_metrics: Path) -> None:
    url = push_policy(PolicyPushConfig(checkpoint=run_dir, repo_id=REPO_ID, metrics=eval_metrics))
    assert url == f"https://huggingface.co/{REPO_ID}"
    checkpoint = resolve_checkpoint(run_dir).path
    repo = hub.repo_dir(REPO_ID)
    uploaded = {p.name for p in repo.iterdir()}
    assert {p.name for p in checkpoint.iterdir()} | {"README.md"} == uploaded

    # from_pretrained by repo id downloads the same weights.
    reloaded = TCNPolicy.from_pretrained(REPO_ID)
    assert {call["filename"] for call in hub.called("hf_hub_download")} >= {"config.json", "model.safetensors"}
    original = load_tcn(checkpoint)
    for name, tensor in original.policy.state_dict().items():
        torch.testing.assert_close(reloaded.state_dict()[name], tensor, rtol=0, atol=0, msg=name)
    # Downloaded by repo id, processors included, it predicts what the checkpoint predicts.
    frames = {
        cam: np.random.default_rng(0).integers(0, 256, (5, *ft.shape[1:], 3), dtype=np.uint8)
        for cam, ft in zip(original.cameras, original.policy.config.image_features.values(), strict=True)
    }
    downloaded = resolve_checkpoint(REPO_ID)
    assert hub.called("snapshot_download")[-1]["repo_type"] == "model"
    assert downloaded.run_dir is None and downloaded.train_config["dataset"]["repo_id"] == tiny_dataset[0]
    np.testing.assert_array_equal(load_tcn(downloaded.path).predict_eef(frames), original.predict_eef(frames))
    assert resolve_checkpoint(checkpoint).path == checkpoint

    # The card: Hub metadata, and figures from config.json, train_config.json, train.log and metrics.json.
    card = ModelCard.load(repo / "README.md")
    assert card.data.library_name == "lerobot" and card.data.pipeline_tag == "robotics"
    assert {"lerobot", "tcn", "rtcn"} <= set(card.data.tags)
    config = json.loads((checkpoint / "config.json").read_text())
    # Trained with the default objective (time-contrastive weight 0): a regressor, and the card says so.
    assert config["tcn_weight"] == 0 and TCN_TAG not in card.data.tags
    assert "It trained on the regression term alone" in card.text
    # Trained from a local root, not named by --dataset-repo-id: the card names it without a Hub link.
    assert card.data.datasets is None and f"`{tiny_dataset[0]}` (a local dataset, not on the Hub)" in card.text
    assert f"`{config['backbone']}`, embedding dim {config['embedding_dim']}" in card.text
    assert f"| Steps | {STEPS} (batch size 4" in card.text
    assert f"Last logged losses (step {STEPS}): `train/loss`" in card.text
    # The tiny run trained on every episode, and the card says so rather than calling them held out; it names
    # the dataset the eval watched.
    assert f"on 2 source episodes of `{tiny_dataset[0]}`\n(0 not seen in training)" in card.text
    overall = EvalMetrics.load(eval_metrics).aggregate.overall
    mean_position, raw = overall.baselines["mean_position"], overall.baselines["unsmoothed"]

    def cells(stats) -> str:
        return f"{stats.mean:.2f} | {stats.median:.2f} | {stats.p95:.2f} | {stats.max:.2f}"

    # Smoothed rows carry the frame-by-frame numbers beside them; the rest involve no predicted path.
    for name, stats, raw_stats in (
        ("prediction (smoothed)", overall.prediction_cm, raw.prediction_cm),
        ("imitation (smoothed)", overall.imitation_cm, raw.imitation_cm),
    ):
        assert f"| {name} | {cells(stats)} | {cells(raw_stats)} |" in card.text, card.text
    for name, stats in (
        ("floor", overall.floor_cm),
        ("mean_position_prediction", mean_position.prediction_cm),
        ("mean_position_imitation", mean_position.imitation_cm),
    ):
        assert f"| {name} | {cells(stats)} |  |  |  |  |" in card.text, card.text
    assert "unsmoothed_" not in card.text  # the raw numbers are columns, not a baseline row
    # A row per watched arm: episodes 0 and 1 are two arms, one episode each, smoothed and raw side by side.
    by_source = EvalMetrics.load(eval_metrics).aggregate.by_source
    assert len(by_source) == 2
    for robot, table in by_source.items():
        smoothed, frame_by_frame = table.prediction_cm, table.baselines["unsmoothed"].prediction_cm
        row = f"| {robot} | 1 | {smoothed.median:.2f} | {smoothed.mean:.2f} | {frame_by_frame.median:.2f} | "
        assert (
            f"{row}{frame_by_frame.mean:.2f} | {table.imitation_cm.mean:.2f} | {table.floor_cm.mean:.2f} |" in card.text
        )
    assert "zero-phase low-pass at 2.0 Hz" in card.text
    assert f'load_tcn(snapshot_download("{REPO_ID}"))' in card.text
    assert 'predict_eef({"front": front_frames, "side": side_frames})' in card.text  # every trained camera


def test_card_links_the_dataset_the_pusher_names(hub, run_dir: Path) -> None:
    push_policy(PolicyPushConfig(checkpoint=run_dir, repo_id=REPO_ID, dataset_repo_id="alice/rtcn_4robots"))
    card = ModelCard.load(hub.repo_dir(REPO_ID) / "README.md")
    assert card.data.datasets == ["alice/rtcn_4robots"]
    assert "[alice/rtcn_4robots](https://huggingface.co/datasets/alice/rtcn_4robots)" in card.text


def test_failure_mid_push_lists_what_is_uploaded(hub, run_dir: Path) -> None:
    hub.fail["upload_file"] = httpx.ConnectError("connection reset by peer")
    with pytest.raises(RtcnError) as failure:
        push_policy(PolicyPushConfig(checkpoint=run_dir, repo_id=REPO_ID))
    message = str(failure.value)
    assert "cannot reach the Hub" in message and "stopped at train_config.json" in message
    assert (
        "already uploaded: the policy (config.json, model.safetensors), the preprocessor, the postprocessor" in message
    )
    assert "rerun the same `rtcn push-policy`" in message


def test_eval_loads_the_policy_by_repo_id(hub, run_dir: Path, tiny_dataset, tmp_path: Path) -> None:
    """`rtcn eval --policy USER/NAME` (docs/hub.md): the pushed checkpoint is downloaded and evaluated."""
    push_policy(PolicyPushConfig(checkpoint=run_dir, repo_id=REPO_ID))
    out = tmp_path / "eval"
    argv = ["eval", "--policy", REPO_ID, "--repo-id", tiny_dataset[0], "--root", str(tiny_dataset[1])]
    assert main([*argv, "--out", str(out), "--episodes", "0", "--targets", "Panda"]) == 0
    metrics = EvalMetrics.load(out / "metrics.json")
    assert metrics.policy.path == str(resolve_checkpoint(REPO_ID).path)
    assert metrics.policy.train_log is None  # a Hub snapshot has no run folder around it
    assert [pair.target for pair in metrics.pairs] == ["Panda"]


def test_card_reports_the_arms_it_never_trained_on(run_dir: Path, new_arms_dataset, eval_metrics, tmp_path) -> None:
    """`--unseen-metrics`: a real eval of Arx5 (not among the run's six training arms) gets its own section; an
    eval of a training arm is refused in one line, so the section cannot call a seen arm unseen."""
    unseen = tmp_path / "unseen"
    argv = ["eval", "--policy", str(run_dir), "--root", str(new_arms_dataset[1]), "--out", str(unseen)]
    assert main([*argv, "--episodes", "0", "--targets", "Panda", "--workers", "1"]) == 0
    out = tmp_path / "exported"
    export = ["export-policy", "--checkpoint", str(run_dir), "--out", str(out), "--repo-id", REPO_ID]
    assert main([*export, "--unseen-metrics", str(unseen / "metrics.json")]) == 0
    card = (out / "README.md").read_text()
    overall = EvalMetrics.load(unseen / "metrics.json").aggregate.overall
    assert "### Arms it never trained on" in card and "watching 1 episode of Arx5" in card
    assert f"prediction median (smoothed) {overall.prediction_cm.median:.2f} cm" in card
    assert f"| Arx5 | 1 | {overall.prediction_cm.median:.2f} |" in card
    with pytest.raises(RtcnError, match="watched Panda, .*which the policy trained on"):
        export_policy(
            PolicyExportConfig(checkpoint=str(run_dir), out=out, repo_id=REPO_ID, unseen_metrics=eval_metrics)
        )
    assert (out / "README.md").read_text() == card  # a refused export leaves the folder as it was


def test_resolve_checkpoint_errors(hub, tmp_path: Path) -> None:
    with pytest.raises(RtcnError, match="neither a local folder nor a Hub repo id"):
        resolve_checkpoint(tmp_path / "missing")
    with pytest.raises(RtcnError, match="model alice/none was not found on the Hub"):
        resolve_checkpoint("alice/none")
    with pytest.raises(RtcnError, match="no policy checkpoint"):
        resolve_checkpoint(tmp_path)
    with pytest.raises(RtcnError, match="pass a pretrained_model folder"):
        load_tcn(tmp_path)


def test_policy_push_errors(hub, run_dir: Path, monkeypatch, tmp_path: Path, capsys) -> None:
    with pytest.raises(RtcnError, match="repo id"):
        push_policy(PolicyPushConfig(checkpoint=run_dir, repo_id="rtcn_tcn"))
    with pytest.raises(RtcnError, match="no policy checkpoint"):
        push_policy(PolicyPushConfig(checkpoint=tmp_path, repo_id=REPO_ID))
    with pytest.raises(RtcnError, match="--metrics .* does not exist"):
        push_policy(PolicyPushConfig(checkpoint=run_dir, repo_id=REPO_ID, metrics=tmp_path / "none.json"))
    with pytest.raises(RtcnError, match="--unseen-metrics .* does not exist"):
        push_policy(PolicyPushConfig(checkpoint=run_dir, repo_id=REPO_ID, unseen_metrics=tmp_path / "none.json"))
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    assert main(["push-policy", "--checkpoint", str(run_dir), "--repo-id", REPO_ID]) == 2
    assert "HF_HUB_OFFLINE is set" in capsys.readouterr().err
    monkeypatch.delenv("HF_HUB_OFFLINE")
    monkeypatch.delenv("HF_TOKEN")
    monkeypatch.setattr("huggingface_hub.constants.HF_TOKEN_PATH", str(tmp_path / "no_token"))
    with pytest.raises(RtcnError, match="hf auth login"):
        push_policy(PolicyPushConfig(checkpoint=run_dir, repo_id=REPO_ID))
    assert not [name for name, _ in hub.calls if name != "hf_hub_download"]


def test_eval_and_compare_read_the_dataset_by_repo_id(
    hub, run_dir: Path, tiny_dataset, lerobot_home: Path, tmp_path: Path
) -> None:
    """`rtcn eval --repo-id` and `rtcn compare --repo-id` without --root: the dataset pushed through the Hub
    stand-in is downloaded into an empty cache and evaluated. The download is the policy's training data by
    content, so the episode counts as seen in training though its root and name differ."""
    push_dataset(PushConfig(root=tiny_dataset[1], repo_id=DATASET_ID))
    out = tmp_path / "eval"
    argv = ["--repo-id", DATASET_ID, "--episodes", "0", "--targets", "Panda"]
    assert main(["eval", "--policy", str(run_dir), "--out", str(out), *argv]) == 0
    metrics = EvalMetrics.load(out / "metrics.json")
    assert metrics.dataset.repo_id == DATASET_ID
    assert Path(metrics.dataset.root).is_relative_to(lerobot_home / "hub")
    assert metrics.evaluated_episodes == [0] and metrics.episodes_seen_in_training == [0]

    out = tmp_path / "compare"
    assert main(["compare", "--policy", f"tcn={run_dir}", "--out", str(out), *argv]) == 0
    compared = EvalMetrics.load(out / "tcn" / "metrics.json")
    assert (compared.dataset.repo_id, compared.dataset.root) == (DATASET_ID, metrics.dataset.root)
    assert compared.aggregate.overall.prediction_cm == metrics.aggregate.overall.prediction_cm
    assert {call["repo_id"] for call in hub.called("snapshot_download")} == {DATASET_ID}


def test_push_policy_takes_a_hub_checkpoint(hub, run_dir: Path) -> None:
    """`rtcn push-policy --checkpoint USER/NAME` (its --help and docs/hub.md): a policy already on the Hub is
    downloaded, loaded and pushed again under another name, the same files with its own card."""
    push_policy(PolicyPushConfig(checkpoint=run_dir, repo_id=REPO_ID))
    copy = "bob/rtcn_tcn"
    assert main(["push-policy", "--checkpoint", REPO_ID, "--repo-id", copy]) == 0
    assert {call["repo_id"] for call in hub.called("snapshot_download")} == {REPO_ID}
    original, pushed = hub.repo_dir(REPO_ID), hub.repo_dir(copy)
    assert sorted(p.name for p in pushed.iterdir()) == sorted(p.name for p in original.iterdir())
    for name in ("config.json", "model.safetensors", "train_config.json"):
        assert (pushed / name).read_bytes() == (original / name).read_bytes(), name
    assert f'load_tcn(snapshot_download("{copy}"))' in ModelCard.load(pushed / "README.md").text
