"""`rtcn adapt`: the shipped policy fine-tuned inside lerobot-train on a few labelled frames of one arm's
episode, written where `rtcn eval` loads it; bad inputs are one line before lerobot-train starts."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from rtcn.cli.main import main
from rtcn.data.episodes import EpisodeReader
from rtcn.policies.tcn.inference import load_tcn
from rtcn.pretrained import DEFAULT_POLICY
from rtcn.runs.checkpoint import load_checkpoint, resolve_checkpoint

WEIGHTS = "model.safetensors"


def test_adapt_fine_tunes_on_the_labelled_frames_and_eval_loads_it(tiny_dataset, tmp_path, capsys):
    _, root = tiny_dataset
    reader = EpisodeReader.open(root)
    episode = reader.index.robots.index("UR5e")
    out = tmp_path / "adapted"
    argv = ["adapt", "--policy", str(DEFAULT_POLICY), "--root", str(root), "--episodes", str(episode)]
    argv += ["--out", str(out), "--steps", "3", "--batch-size", "4", "--frames", "4", "--num-workers", "0"]
    assert main(argv) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith(f"adapted {resolve_checkpoint(DEFAULT_POLICY).path} for 3 steps on UR5e episodes")
    assert line.endswith(f"(4 labelled frames of 20): {out / 'pretrained_model'}")

    adapted = resolve_checkpoint(out)
    assert (
        adapted.path
        == (out / "pretrained_model").resolve()
        == (out / "checkpoints" / "000003" / "pretrained_model").resolve()
    )
    assert adapted.step == 3
    start = sum(reader.index.lengths[:episode])
    config = json.loads((adapted.path / "config.json").read_text())
    assert config["label_frames"] == [start, start + 6, start + 13, start + 19]  # evenly spaced, first to last
    train_config = json.loads((adapted.path / "train_config.json").read_text())
    assert train_config["dataset"]["episodes"] == [episode]  # the other episodes not read
    before, after = load_file(resolve_checkpoint(DEFAULT_POLICY).path / WEIGHTS), load_file(adapted.path / WEIGHTS)
    assert any(not torch.equal(before[k], after[k]) for k in before)  # it trained

    _, runner = load_checkpoint(out)
    ep = reader.read(episode)
    eef = runner.predict_eef(ep.images, camera_labels=ep.camera_labels)
    assert eef.shape == (len(ep), 3) and np.isfinite(eef).all()


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--episodes", "0", "99"], r"--episodes 99 not in .*: it has episodes 0\.\.5"),
        (["--episodes", "1", "1"], "--episodes must be distinct and non-empty, got 1 1"),
        (["--episodes", "1", "--frames", "0"], "--frames must be"),
        (["--episodes", "1", "--policy", "/no/such/policy"], "no policy at /no/such/policy"),
    ],
)
def test_bad_adapt_input_is_one_line(tiny_dataset, tmp_path, capsys, flags, message):
    _, root = tiny_dataset
    argv = ["adapt", "--root", str(root), "--out", str(tmp_path / "out")]
    argv += flags if "--policy" in flags else ["--policy", str(DEFAULT_POLICY), *flags]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err
    assert not Path(tmp_path / "out").exists()


def test_a_keypoint_reader_adapts_on_a_subset_of_its_cameras(tiny_run, tmp_path, capsys):
    """The shipped keypoint reader films more cameras than this front-only collection: it adapts on the one it
    has (its heatmap head is shared by every camera); the regression reader, whose head has a slot per camera,
    names the ones missing."""
    root = tmp_path / "front_only"
    plan = ["--robots", "Panda", "--episodes", "1", "--frames", "4", "--image-size", "32", "--cameras", "front"]
    assert main(["collect", "--root", str(root), "--repo-id", "local/front", *plan, "--workers", "1"]) == 0
    argv = ["adapt", "--root", str(root), "--episodes", "0", "--steps", "1", "--batch-size", "2"]
    assert main([*argv, "--policy", str(DEFAULT_POLICY), "--out", str(tmp_path / "keypoint")]) == 0
    assert load_tcn(tmp_path / "keypoint" / "pretrained_model").cameras == load_tcn(DEFAULT_POLICY).cameras
    assert main([*argv, "--policy", str(tiny_run), "--out", str(tmp_path / "regression")]) == 2
    err = capsys.readouterr().err
    assert "the policy reads cameras front side; " in err and "lacks side (it has front)" in err


def test_clicked_pixels_train_in_place_of_the_datasets_labels(tiny_dataset, tmp_path, capsys):
    _, root = tiny_dataset
    episode = EpisodeReader.open(root).index.robots.index("Jaco")
    clicks = [
        {"episode": episode, "frame": 0, "camera": "front", "pixel": [30.0, 20.5]},
        {"episode": episode, "frame": 0, "camera": "side", "pixel": [12.0, 40.0]},
        {"episode": episode, "frame": 7, "camera": "front", "pixel": [33.0, 22.0]},
    ]
    labels = tmp_path / "clicks.json"
    labels.write_text(json.dumps({"labels": clicks}))
    out = tmp_path / "adapted"
    argv = ["adapt", "--policy", str(DEFAULT_POLICY), "--root", str(root), "--episodes", str(episode)]
    argv += [
        "--out",
        str(out),
        "--steps",
        "2",
        "--batch-size",
        "20",
        "--num-workers",
        "0",
        "--pixel-labels",
        str(labels),
    ]
    assert main(argv) == 0
    assert capsys.readouterr().out.strip().endswith(f"(3 clicked pixels in 2 of 20 frames): {out / 'pretrained_model'}")
    start = 20 * episode  # every episode of the tiny dataset has 20 frames
    config = json.loads((out / "pretrained_model" / "config.json").read_text())
    assert config["pixel_labels"] == [[start, 0, 30.0, 20.5], [start, 1, 12.0, 40.0], [start + 7, 0, 33.0, 22.0]]
    steps = [line for line in (out / "train.log").read_text().splitlines() if "reg_loss:" in line]
    assert steps and all("reg_loss:0.000" in line for line in steps)  # no recorded label trained


@pytest.mark.parametrize(
    ("labels", "message"),
    [
        ("not json", "not a file of clicked pixels"),
        (
            {"labels": [{"episode": 1, "frame": 0, "camera": "top", "pixel": [1, 1]}]},
            "unknown camera 'top'; the policy reads front, side",
        ),
        (
            {"labels": [{"episode": 1, "frame": 20, "camera": "front", "pixel": [1, 1]}]},
            r"frame 20 is not in episode 1 \(frames 0\.\.19\)",
        ),
        (
            {"labels": [{"episode": 2, "frame": 0, "camera": "front", "pixel": [1, 1]}]},
            "episode 2 is not one of --episodes 1",
        ),
        (
            {"labels": [{"episode": 1, "frame": 0, "camera": "front", "pixel": [70, 1]}]},
            r"pixel \[70, 1\] is not \[u, v\] inside the 64x64 image",
        ),
    ],
)
def test_a_bad_pixel_label_file_is_one_line(tiny_dataset, tmp_path, capsys, labels, message):
    _, root = tiny_dataset
    path = tmp_path / "clicks.json"
    path.write_text(labels if isinstance(labels, str) else json.dumps(labels))
    argv = ["adapt", "--policy", str(DEFAULT_POLICY), "--root", str(root), "--episodes", "1"]
    assert main([*argv, "--out", str(tmp_path / "out"), "--pixel-labels", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err
