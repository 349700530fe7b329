"""The tcn policy inside the real lerobot-train loop, on datasets the real collector recorded."""

import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rtcn.cli.main import build_parser
from rtcn.cli.main import main as rtcn_main
from rtcn.cli.train import train_job
from rtcn.data.episodes import load_episode
from rtcn.errors import RtcnError
from rtcn.policies.tcn.inference import load_tcn
from rtcn.robots import DEFAULT_ROBOTS
from rtcn.runs.best_checkpoint import select_best_checkpoint, write_scores
from rtcn.runs.checkpoint import (
    BEST,
    LAST_STEP,
    held_out_episodes,
    load_checkpoint,
    resolve_checkpoint,
    training_dataset,
)
from rtcn.runs.train import SEED_TCN_WEIGHT, run_training, train_command

REPO = Path(__file__).resolve().parent.parent
# A narrower net and fewer frames per triplet keep each step cheap on two cores; loading in the training process
# spares lerobot-train's spawned loader workers (seconds each to start; the CLI test below runs rtcn's default 2).
SMALL = ["--policy.conv_channels=16", "--policy.pos_window=1", "--policy.neg_window=5", "--num_workers=0"]


def test_single_frame_config_loads_each_sample_without_delta_queries(two_episode_dataset):
    """The default config (regression alone) names no delta indices: LeRobot then reads each sample's own row
    and frames, the very values a delta of [0] queries (less its frame axis), at about half the loading cost."""
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from rtcn.policies.tcn import TCNConfig

    assert TCNConfig(device="cpu").observation_delta_indices is None
    repo_id, root = two_episode_dataset
    plain = LeRobotDataset(repo_id, root=root)
    keys = [key for key in plain.meta.features if key.startswith("observation")]
    queried = LeRobotDataset(repo_id, root=root, delta_timestamps={key: [0.0] for key in keys})
    for i in (0, 13, len(plain) - 1):
        sample, delta = plain[i], queried[i]
        for key in keys:
            torch.testing.assert_close(sample[key], delta[key].reshape(sample[key].shape), rtol=0, atol=0)


def test_trains_on_the_six_arms_and_checkpoint_predicts(tiny_dataset, tiny_run, tmp_path):
    """The shared 2-step run (conftest) on robosuite's six arms: its log and checkpoints, and the checkpoint
    predicts and embeds every arm's frames."""
    repo_id, root = tiny_dataset
    out = tiny_run
    log = (out / "train.log").read_text()
    for metric in ("tcn_loss:", "reg_loss:", "eef_err_cm:", "triplet_acc:"):
        assert metric in log
    assert (out / "checkpoints" / "000002" / "pretrained_model" / "model.safetensors").is_file()

    checkpoint, runner = load_checkpoint(out)  # the run folder: its last checkpoint
    assert checkpoint.run_dir == out and checkpoint.train_log == out / "train.log"
    assert runner.cameras == ["front", "side"]
    for index, robot in enumerate(DEFAULT_ROBOTS):
        episode = load_episode(root, index, repo_id)
        assert episode.robot == robot
        predicted = runner.predict_eef(episode.images)
        assert predicted.shape == (len(episode), 3) and np.isfinite(predicted).all()
        # One camera alone also predicts (the imitation input may be a single view).
        assert runner.predict_eef({"front": episode.images["front"]}).shape == (len(episode), 3)
    assert runner.embed(episode.images["side"], "side").shape == (len(episode), 32)
    with pytest.raises(RtcnError, match="unknown camera 'top'"):
        runner.embed(episode.images["side"], "top")
    with pytest.raises(RtcnError, match="uint8"):
        runner.embed(episode.images["side"][:, :32], "side")

    not_tcn = tmp_path / "act_model"
    shutil.copytree(out / "checkpoints" / "last" / "pretrained_model", not_tcn)
    config = json.loads((not_tcn / "config.json").read_text())
    (not_tcn / "config.json").write_text(json.dumps(config | {"type": "act"}))
    with pytest.raises(RtcnError, match="holds a 'act' policy"):
        load_tcn(not_tcn)


@pytest.mark.parametrize(
    ("loss", "weight_flags", "weight"),
    [("npairs", [], SEED_TCN_WEIGHT), ("mv_triplet", ["--policy.tcn_weight=0.3"], 0.3)],
)
def test_multi_view_and_npairs_losses_train_through_lerobot_train(tiny_dataset, tmp_path, loss, weight_flags, weight):
    """`rtcn train --loss npairs|mv_triplet` runs the stock loop and logs the TCN term; naming a loss turns the
    term on at the seed's weight (the policy's default is 0), and a --policy.tcn_weight override wins."""
    repo_id, root = tiny_dataset
    overrides = [*SMALL, *weight_flags, "--log_freq=1"]
    out = run_training(root, repo_id, tmp_path / "run", steps=2, batch_size=4, loss=loss, overrides=overrides)
    config = load_tcn(out / "checkpoints" / "last" / "pretrained_model").policy.config
    assert (config.tcn_loss, config.tcn_weight) == (loss, weight)
    logged = [line for line in (out / "train.log").read_text().splitlines() if "tcn_loss:" in line]
    assert len(logged) == 2, logged  # one line per step at log_freq 1
    for line in logged:
        value, accuracy = (float(line.split(f"{key}:")[1].split()[0]) for key in ("tcn_loss", "triplet_acc"))
        # Skipped, the term logs 0 and accuracy 0; computed, a loss of 0 means every triplet was already right.
        assert np.isfinite(value) and (value > 0 or accuracy == 1), line


def test_held_out_loss_and_best_checkpoint(two_episode_dataset, tmp_path, capsys):
    repo_id, root = two_episode_dataset
    overrides = [*SMALL, "--dataset.eval_split=0.5", "--eval_steps=2", "--save_freq=2", "--log_freq=2"]
    out = run_training(root, repo_id, tmp_path / "run", steps=4, batch_size=4, loss="supervised", overrides=overrides)
    log = (out / "train.log").read_text()
    assert "step 2: eval_loss=" in log and "step 4: eval_loss=" in log

    train_config = json.loads((out / "checkpoints" / "last" / "pretrained_model" / "train_config.json").read_text())
    assert held_out_episodes(train_config, training_dataset(train_config)) == [1]
    best, scores = select_best_checkpoint(out)
    assert [s.step for s in scores] == [2, 4]
    # Scored on the held-out episode 1, not on the trained episode 0.
    errors = [s.eef_err_cm for s in scores]
    assert errors == [s.eef_err_cm for s in select_best_checkpoint(out, [1])[1]]
    assert errors != [s.eef_err_cm for s in select_best_checkpoint(out, [0])[1]]
    assert load_tcn(best.path).policy.config.tcn_weight == 0  # --loss supervised: regression alone

    # Before `rtcn best-checkpoint`, a run folder means its last checkpoint; after, the selected one.
    before = resolve_checkpoint(out)
    assert (before.step, before.selected_by) == (4, LAST_STEP)
    assert rtcn_main(["best-checkpoint", "--run-dir", str(out)]) == 0
    after = resolve_checkpoint(out)
    assert (after.step, after.selected_by, after.path) == (best.step, BEST, best.path)

    # Force the selection to the earlier step (as if it had scored best): the run folder follows it,
    # and `rtcn eval --policy RUN_DIR` evaluates step 2, not checkpoints/last (step 4), and says so.
    write_scores(out, scores[0], scores)
    picked = resolve_checkpoint(out)
    assert picked.step == 2 and picked.path == out / "checkpoints" / "000002" / "pretrained_model"
    assert resolve_checkpoint(out / "checkpoints" / "last").step == 4  # a step folder is taken as given
    eval_out = tmp_path / "eval"
    argv = ["eval", "--policy", str(out), "--root", str(root), "--out", str(eval_out)]
    assert rtcn_main([*argv, "--episodes", "1", "--targets", "Panda", "--smoothing-hz", "0"]) == 0
    policy = json.loads((eval_out / "metrics.json").read_text())["policy"]
    assert policy["step"] == 2 and policy["selected_by"] == BEST and policy["path"] == str(picked.path)
    assert "at step 2 (best_checkpoint.json)" in capsys.readouterr().out
    assert "step 2, chosen by `rtcn best-checkpoint`" in (eval_out / "report.md").read_text()

    # A selection that names a step the run no longer holds fails with one clear line.
    shutil.rmtree(out / "checkpoints" / "000002")
    with pytest.raises(RtcnError, match="selects step 2, which .* no longer holds"):
        resolve_checkpoint(out)


def test_bad_policy_flag_fails_at_start(tiny_dataset, tmp_path):
    repo_id, root = tiny_dataset
    with pytest.raises(RtcnError, match="pos_window") as failure:
        run_training(root, repo_id, tmp_path / "run", steps=2, overrides=["--policy.pos_window=9"], quiet=True)
    assert not (tmp_path / "run" / "checkpoints").exists()
    # docs/policy.md: the message is the command line, then lerobot-train's tail, ending with the one line.
    lines = str(failure.value).strip().splitlines()
    assert "--policy.pos_window=9" in lines[0] and "pos_window (9) must be smaller" in lines[-1], lines


def test_found_without_discovery_flag(tiny_dataset, tmp_path):
    """With plugins/lerobot_policy_tcn installed, lerobot-train knows --policy.type=tcn with no discovery flag."""
    pytest.importorskip("lerobot_policy_tcn")
    repo_id, root = tiny_dataset
    argv = train_command(root, repo_id, tmp_path / "run", overrides=["--policy.pos_window=9"])
    argv = [arg for arg in argv[1:] if not arg.startswith("--policy.discover_packages_path")]
    proc = subprocess.run(
        [sys.executable, "-m", "lerobot.scripts.lerobot_train", *argv], capture_output=True, text=True
    )
    # Our own config check ran, so the type resolved to TCNConfig (an unknown type fails differently).
    assert proc.returncode != 0 and "pos_window (9) must be smaller" in proc.stdout + proc.stderr


def _readme_train_flags() -> dict[str, str]:
    """The `--key=value` flags of README's lerobot-train command (the block `rtcn train` claims to run)."""
    readme = (REPO / "README.md").read_text()
    block = next(b for b in re.findall(r"```bash\n(.*?)```", readme, re.S) if "lerobot-train --policy.type=tcn" in b)
    words = shlex.split(block.replace("\\\n", " ").split("\n")[0])
    return dict(w[2:].split("=", 1) for w in words if w.startswith("--"))


def test_rtcn_train_defaults_are_the_readme_command(two_episode_dataset, tmp_path):
    """With no flag but the dataset and --out, `rtcn train` builds README's lerobot-train command: every flag
    README shows, with README's value (its dataset and output placeholders aside)."""
    repo_id, root = two_episode_dataset
    out = tmp_path / "run"
    args = build_parser().parse_args(["train", "--root", str(root), "--out", str(out)])
    command = dict(w[2:].split("=", 1) for w in train_job(args).command()[1:])
    readme = _readme_train_flags()
    placeholders = {"dataset.repo_id": repo_id, "dataset.root": str(root), "output_dir": str(out)}
    assert {key: placeholders.get(key, value) for key, value in readme.items()} == {key: command[key] for key in readme}
    # Beyond README's block: the discovery flag (README: "without it add ...") and the log interval.
    assert set(command) - set(readme) == {"policy.discover_packages_path", "log_freq"}


def test_rtcn_train_end_to_end_logs_the_exact_command_it_ran(two_episode_dataset, tmp_path, capsys):
    """A tiny `rtcn train` through the CLI: lerobot-train runs, train.log's first line is the command (as
    lerobot-train's own train_config.json confirms it ran), and the checkpoint loads. One loader worker: the
    suite's one lerobot-train run that loads in a worker process (each costs seconds to spawn)."""
    repo_id, root = two_episode_dataset
    out = tmp_path / "run"
    argv = ["train", "--root", str(root), "--out", str(out), "--steps", "2", "--batch-size", "4", "--eval-every", "1"]
    argv += ["--num-workers", "1"]
    assert rtcn_main(argv) == 0
    assert f"checkpoints in {out / 'checkpoints'}; log in {out / 'train.log'}" in capsys.readouterr().out
    expected = [
        "lerobot-train",
        "--policy.discover_packages_path=rtcn",
        "--policy.type=tcn",
        f"--dataset.repo_id={repo_id}",
        f"--dataset.root={root}",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--steps=2",
        "--batch_size=4",
        f"--output_dir={out}",
        "--dataset.eval_split=0.1",
        "--eval_steps=1",
        "--save_freq=1",
        "--log_freq=1",
        "--num_workers=1",
    ]
    assert (out / "train.log").read_text().splitlines()[0] == f"$ {shlex.join(expected)}"
    ran = json.loads((out / "checkpoints" / "last" / "pretrained_model" / "train_config.json").read_text())
    assert (ran["steps"], ran["batch_size"], ran["eval_steps"], ran["save_freq"], ran["log_freq"]) == (2, 4, 1, 1, 1)
    assert (ran["num_workers"], ran["output_dir"], ran["policy"]["device"]) == (1, str(out), "cpu")
    assert (ran["dataset"]["repo_id"], ran["dataset"]["root"], ran["dataset"]["eval_split"]) == (
        repo_id,
        str(root),
        0.1,
    )
    assert held_out_episodes(ran, training_dataset(ran)) == [1]  # 0.1 of Panda's two episodes: the last one
    assert [p.name for p in sorted((out / "checkpoints").iterdir())] == ["000001", "000002", "last"]
    assert load_tcn(out / "checkpoints" / "last" / "pretrained_model").policy.config.tcn_weight == 0
