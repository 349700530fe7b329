"""docs/policy.md's data-parallel command, run: `accelerate launch --multi_gpu --num_processes 2 lerobot-train ...`
trains the tcn policy in two CPU processes (DDP over gloo) and writes a checkpoint that loads."""

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import collect_tiny

from rtcn.policies.tcn.inference import load_tcn
from rtcn.runs.train import train_command

BIN = Path(sys.executable).parent  # the venv's accelerate and lerobot-train scripts
TIMEOUT_S = 300  # the run takes ~10 s on 2 idle cores


def _free_port() -> int:
    """A port nobody listens on: the launcher's default 29500 may be taken by another run on the machine."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_cpu_processes_write_a_checkpoint(tmp_path):
    # Its own small collection (this file runs alone, after the rest of the suite): one arm, two cameras.
    repo_id, root = collect_tiny(tmp_path / "dataset", "local/rtcn_accelerate", robots=["Panda"], episodes=2, frames=6)
    out = tmp_path / "run"
    argv = train_command(root, repo_id, out, steps=2, batch_size=2, overrides=["--num_workers=0", "--log_freq=1"])
    # Everything on the loopback interface, one torch thread per process: two processes share the cores.
    launch = [str(BIN / "accelerate"), "launch", "--multi_gpu", "--num_processes=2", "--num_machines=1"]
    launch += ["--main_process_ip=127.0.0.1", f"--main_process_port={_free_port()}", "--num_cpu_threads_per_process=1"]
    launch += ["--mixed_precision=no", "--dynamo_backend=no", str(BIN / "lerobot-train")]
    env = {**os.environ, "GLOO_SOCKET_IFNAME": "lo"}
    log_path = tmp_path / "launch.log"
    with log_path.open("w") as log_file:  # a file, not a pipe: a hung run still leaves its log to read
        try:
            run = subprocess.run(
                [*launch, *argv[1:]], stdout=log_file, stderr=subprocess.STDOUT, env=env, timeout=TIMEOUT_S
            )
        except subprocess.TimeoutExpired:
            pytest.fail(f"accelerate launch ran past {TIMEOUT_S} s; its log ends:\n{log_path.read_text()[-3000:]}")
    log = log_path.read_text()
    assert run.returncode == 0, log[-3000:]
    # Two ranks, each with its own batch of 2: lerobot-train reports the global batch.
    assert "Effective batch size: 2 x 2 = 4" in log, log[-3000:]
    pretrained = out / "checkpoints" / "000002" / "pretrained_model"
    assert (pretrained / "model.safetensors").is_file()
    assert load_tcn(pretrained).cameras == ["front", "side"]
