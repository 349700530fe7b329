"""`rtcn demo` end to end (collect, replay, lerobot-train, the shipped policy's cross-robot eval, report), sized
down by its own flags: one arm, 2 episodes x 10 frames at 64 px, 2 training steps, one process (the suite keeps
both cores busy already)."""

import json

import imageio.v3 as iio

from rtcn.cli.demo import DemoConfig
from rtcn.cli.main import main
from rtcn.collect.recorder import FAULT_ENV
from rtcn.data.index import read_index
from rtcn.eval.metrics_schema import EvalMetrics
from rtcn.pretrained import default_policy_cameras
from rtcn.runs.train_log import read_train_log


def test_demo_runs_end_to_end_and_reports_what_it_ran(tmp_path, capsys):
    out = tmp_path / "demo"
    (out / "stale").mkdir(parents=True)  # the output folder is replaced
    argv = ["demo", "--out", str(out), "--robots", "Panda", "--episodes", "2", "--frames", "10", "--workers", "1"]
    assert main([*argv, "--image-size", "64", "--train-steps", "2", "--batch-size", "4"]) == 0
    assert f"report: {out / 'report.md'}" in capsys.readouterr().out
    assert not (out / "stale").exists()

    index = read_index(out / "dataset")
    assert index.robots == ("Panda", "Panda") and index.lengths == (10, 10) and index.image_size == 64
    replay = json.loads((out / "replay" / "replay_ep000_Panda_on_Sawyer.json").read_text())
    assert (replay["source_robot"], replay["target_robot"], replay["frames"]) == ("Panda", "Sawyer", 10)
    assert (out / "train" / "checkpoints" / "000002" / "pretrained_model" / "model.safetensors").is_file()

    # The shipped policy on the arm's first episode x the demo's targets.
    shipped = EvalMetrics.load(out / "eval_pretrained" / "metrics.json")
    assert shipped.evaluated_episodes == [0] and [p.target for p in shipped.pairs] == DemoConfig().targets

    report = (out / "report.md").read_text()
    err = replay["tracking_error_cm"]
    assert "## Ground-truth replay: Panda episode 0 on Sawyer" in report
    assert f"mean {err['mean']:.2f} cm, median {err['median']:.2f} cm" in report
    imitation = shipped.aggregate.overall.imitation_cm  # the shipped policy's numbers, not the smoke run's
    row = f"| imitation (robot B following the prediction) | {imitation.median:.2f} | {imitation.mean:.2f} |"
    assert row in report
    assert "](eval_pretrained/report.md)" in report and (out / "eval_pretrained" / "report.md").is_file()
    # The smoke training's losses, held-out included (eval_split 1/2: the last episode), from its own log.
    curves = read_train_log(out / "train" / "train.log", 1)
    train_loss, held_out = curves["train/loss"][1], curves["eval/loss"][1]
    assert f"training loss {train_loss[0]:.3f} -> {train_loss[-1]:.3f}" in report
    assert f"held-out loss {held_out[0]:.3f} -> {held_out[-1]:.3f}" in report
    assert "](train_losses.png)" in report and (out / "train_losses.png").is_file()
    # The demo films what the shipped policy reads; one row per arm collected, 4 moments x every camera across.
    assert list(index.cameras) == default_policy_cameras()
    assert iio.imread(out / "contact_sheet.png").shape == (64, 4 * len(index.cameras) * 64, 3)


def test_failing_demo_leaves_an_existing_out_as_it_was(tmp_path, monkeypatch, capsys):
    """The demo replaces --out only once it has succeeded: a run whose collection fails exits 2 and leaves the
    old folder's files, contents and times, as they were, with nothing beside it."""
    out = tmp_path / "demo"
    (out / "eval").mkdir(parents=True)
    (out / "report.md").write_text("the last good demo")
    (out / "eval" / "metrics.json").write_text("{}")
    before = {str(f): (f.read_text(), f.stat().st_mtime_ns) for f in out.rglob("*") if f.is_file()}
    monkeypatch.setenv(FAULT_ENV, "Panda:0:2")  # the first episode fails both its attempts
    # One process: the failure is the point, not two collection workers starting up to meet it (8.8 -> 1.2 s).
    argv = ["demo", "--out", str(out), "--robots", "Panda", "--episodes", "2", "--frames", "4", "--workers", "1"]
    assert main([*argv, "--image-size", "32", "--train-steps", "1", "--batch-size", "2"]) == 2
    assert "failed twice" in capsys.readouterr().err
    assert {str(f): (f.read_text(), f.stat().st_mtime_ns) for f in out.rglob("*") if f.is_file()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["demo"]
