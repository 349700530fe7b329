"""docs/policy.md's data-parallel command, run: `accelerate launch --multi_gpu --num_processes 2 lerobot-train ...`
trains the tcn policy in two CPU processes (DDP over gloo) and writes a checkpoint that loads."""

import subprocess
import sys
from pathlib import Path

from rtcn.policies.tcn.inference import load_tcn
from rtcn.runs.train import train_command

BIN = Path(sys.executable).parent  # the venv's accelerate and lerobot-train scripts


def test_two_cpu_processes_write_a_checkpoint(tiny_dataset, tmp_path):
    repo_id, root = tiny_dataset
    out = tmp_path / "run"
    argv = train_command(root, repo_id, out, steps=2, batch_size=2, overrides=["--num_workers=0", "--log_freq=1"])
    launch = [str(BIN / "accelerate"), "launch", "--multi_gpu", "--num_processes=2", "--num_machines=1"]
    launch += ["--mixed_precision=no", "--dynamo_backend=no", str(BIN / "lerobot-train")]
    run = subprocess.run([*launch, *argv[1:]], capture_output=True, text=True, timeout=600)
    log = run.stdout + run.stderr
    assert run.returncode == 0, log[-3000:]
    # Two ranks, each with its own batch of 2: lerobot-train reports the global batch.
    assert "Effective batch size: 2 x 2 = 4" in log, log[-3000:]
    pretrained = out / "checkpoints" / "000002" / "pretrained_model"
    assert (pretrained / "model.safetensors").is_file()
    assert load_tcn(pretrained).cameras == ["front", "side"]
