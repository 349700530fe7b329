"""LeRobot's own dataset editor on rtcn data, then rtcn on what it wrote.

`lerobot-edit-dataset` runs as a user runs it (a subprocess) on a real tiny collection: it deletes an
episode, splits the episodes in two and merges the halves back in the other order. It writes LeRobot's
metadata afresh and does not carry `meta/rtcn_collection.json` over; rtcn reads what it needs (each
episode's robot, cameras, image size, fps, each episode's content) from LeRobot's metadata, so `rtcn
validate`, `rtcn train` and `rtcn eval` need no such file, and the eval tells the episodes a policy trained
on by their content, whatever their new indices.
"""

import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY_FRAMES
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from rtcn.cli.main import main
from rtcn.data.features import camera_label_keys, joint_label_keys
from rtcn.data.index import read_index
from rtcn.data.layout import COLLECTION_PATH
from rtcn.data.validate import STATS, stat_agrees, validate_dataset
from rtcn.eval.metrics_schema import EvalMetrics

# How the editor once died in a clean-clone CI run (1 run in about 10), after its last log line ("Dataset saved
# to ..."): SIGABRT from a C++ thread still joinable at interpreter exit, inside LeRobot's process.
EXIT_ABORT = "terminate called without an active exception"


def edit(*flags: str) -> None:
    """`lerobot-edit-dataset FLAGS`; it must succeed. An abort at exit (EXIT_ABORT) is rerun once into a clean
    output folder; the rerun must exit 0, and every other failure fails at once."""
    cmd = [sys.executable, "-m", "lerobot.scripts.lerobot_edit_dataset", *flags]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode == -signal.SIGABRT and EXIT_ABORT in run.stdout + run.stderr:
        shutil.rmtree(next(f.split("=", 1)[1] for f in flags if f.startswith("--new_root=")), ignore_errors=True)
        run = subprocess.run(cmd, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]


@pytest.fixture(scope="module")
def edited(tiny_dataset, tmp_path_factory) -> dict[str, Path]:
    """The tiny collection with episode 1 deleted; split into its first and second half; the halves merged
    back second half first."""
    repo_id, root = tiny_dataset
    out = tmp_path_factory.mktemp("edited")
    episodes = len(read_index(root).robots)
    halves = {"first": list(range(episodes // 2)), "second": list(range(episodes // 2, episodes))}
    source = [f"--repo_id={repo_id}", f"--root={root}"]
    delete = ["--operation.type=delete_episodes", "--operation.episode_indices=[1]"]
    edit(*source, "--new_repo_id=local/deleted", f"--new_root={out / 'deleted'}", *delete)
    edit(*source, f"--new_root={out / 'split'}", "--operation.type=split", f"--operation.splits={json.dumps(halves)}")
    parts = {name: out / "split" / name for name in halves}
    merge = [f"--operation.repo_ids={json.dumps(['local/second', 'local/first'])}"]
    merge.append(f"--operation.roots={json.dumps([str(parts['second']), str(parts['first'])])}")
    edit("--new_repo_id=local/merged", f"--new_root={out / 'merged'}", "--operation.type=merge", *merge)
    return {"deleted": out / "deleted", **parts, "merged": out / "merged"}


def test_validate_passes_every_edit(tiny_dataset, edited, capsys) -> None:
    """Each edited dataset validates, without meta/rtcn_collection.json, and its episodes keep their robots."""
    robots = read_index(tiny_dataset[1]).robots
    half = len(robots) // 2
    expected = {
        "deleted": robots[:1] + robots[2:],
        "first": robots[:half],
        "second": robots[half:],
        "merged": robots[half:] + robots[:half],
    }
    for name, root in edited.items():
        assert not (root / COLLECTION_PATH).exists()
        assert main(["validate", "--root", str(root)]) == 0, capsys.readouterr()
        frames = TINY_FRAMES * len(expected[name])
        assert capsys.readouterr().out.startswith(f"{root}: {len(expected[name])} episodes, {frames} frames")
        assert read_index(root).robots == expected[name], name
    # rtcn's card describes the collection from its record, which the editor dropped: one line saying what to do.
    assert main(["card", "--root", str(edited["merged"]), "--output", str(edited["merged"].parent / "card.md")]) == 2
    assert "lerobot-edit-dataset does not copy it" in capsys.readouterr().err


def test_lerobot_stats_agree_with_validate(tiny_dataset, edited, tmp_path) -> None:
    """LeRobotDataset's stats (meta/stats.json, which the policy's normalizer copies) are those `rtcn validate`
    computes from the data, for the collection and after every edit; stats that disagree are a problem
    validate names (before, it never read meta/stats.json)."""
    roots = {"collected": tiny_dataset[1], **edited}
    for name, root in roots.items():
        report = validate_dataset(root, decode_videos=False)
        assert report.ok, report.problems
        assert set(report.stats) == {
            "action",
            "observation.eef_pos",
            "observation.eef_quat",
            "observation.robot_index",
            "observation.state",
            *camera_label_keys(["front", "side"]),  # the camera labels survive every edit, stats and all
            *joint_label_keys(["front", "side"]),
        }
        stats = LeRobotDataset(f"local/{name}", root=root).meta.stats
        for key, computed in report.stats.items():
            for stat in computed:
                assert stat_agrees(stat, np.ravel(stats[key][stat]), computed), (name, key, stat, stats[key][stat])
    stale = tmp_path / "stale"
    shutil.copytree(tiny_dataset[1], stale)
    recorded = json.loads((stale / STATS).read_text())
    recorded["observation.eef_pos"]["mean"][0] += 0.01  # 1 cm: a hand-edited dataset whose stats were kept
    (stale / STATS).write_text(json.dumps(recorded))
    problems = validate_dataset(stale, decode_videos=False).problems
    assert len(problems) == 1 and problems[0].startswith(f"{STATS}: observation.eef_pos mean is"), problems


def test_train_on_a_split_then_eval_on_the_merge(edited, tmp_path) -> None:
    """`rtcn train` on the first half, then `rtcn eval` on the merge, where that half's episodes come second:
    by default it evaluates the episodes the policy did not train on (the second half's, now first), and an
    episode of the first half, named, counts as seen in training (before, the merge was "another dataset"
    and every episode counted as held out)."""
    run = tmp_path / "run"
    argv = ["train", "--root", str(edited["first"]), "--out", str(run), "--steps", "1", "--batch-size", "2"]
    assert main([*argv, "--eval-split", "0", "--num-workers", "0"]) == 0
    unseen = len(read_index(edited["second"]).robots)
    argv = ["eval", "--policy", str(run), "--root", str(edited["merged"]), "--targets", "Panda", "--workers", "1"]
    assert main([*argv, "--out", str(tmp_path / "held_out")]) == 0
    metrics = EvalMetrics.load(tmp_path / "held_out" / "metrics.json")
    assert metrics.evaluated_episodes == list(range(unseen)) and metrics.episodes_seen_in_training == []
    assert main([*argv, "--out", str(tmp_path / "seen"), "--episodes", str(unseen)]) == 0
    metrics = EvalMetrics.load(tmp_path / "seen" / "metrics.json")
    assert metrics.evaluated_episodes == [unseen] and metrics.episodes_seen_in_training == [unseen]
