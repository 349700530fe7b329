"""`rtcn eval --render`: by default robot B's imitation is rendered for each source robot's first episode only,
the other pairs replayed unrendered; every cm number is the one `--render all` writes, and metrics.json names
the rendered pairs."""

import json
from pathlib import Path

import pytest

import rtcn.eval.cross_robot
from rtcn.cli.main import main as rtcn_main
from rtcn.eval.cross_robot import METRICS_FILE
from rtcn.eval.metrics_schema import without_imitation_alignment
from rtcn.pretrained import DEFAULT_POLICY
from rtcn.sim.replay import replay_trajectory

TARGET = "Sawyer"


def _eval(root: Path, out: Path, *flags: str) -> tuple[dict, int]:
    """metrics.json of `rtcn eval` of the shipped policy on both Panda episodes onto TARGET (one process, so the
    replays are seen here), and how many replays rendered a camera."""
    rendered = []

    def counted(robot, targets, gripper=None, cameras=("front", "side"), *args, **kwargs):
        rendered.append(bool(cameras))
        return replay_trajectory(robot, targets, gripper, cameras, *args, **kwargs)

    argv = ["eval", "--policy", str(DEFAULT_POLICY), "--root", str(root), "--out", str(out)]
    argv += ["--episodes", "0", "1", "--targets", TARGET, "--workers", "1", *flags]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rtcn.eval.cross_robot, "replay_trajectory", counted)
        assert rtcn_main(argv) == 0
    return json.loads((out / METRICS_FILE).read_text()), sum(rendered)


def test_default_renders_one_episode_per_source_with_the_cm_numbers_of_render_all(two_episode_dataset, tmp_path):
    _, root = two_episode_dataset
    report, report_renders = _eval(root, tmp_path / "report")
    every, every_renders = _eval(root, tmp_path / "all", "--render", "all")
    assert (report["config"]["render"], every["config"]["render"]) == ("report", "all")
    assert (report_renders, every_renders) == (1, 2)  # robot B's imitation of episode 0, and of episode 1 too
    panda_0, panda_1 = ({"episode": ep, "source": "Panda", "target": TARGET} for ep in (0, 1))
    assert report["rendered_pairs"] == [panda_0] and every["rendered_pairs"] == [panda_0, panda_1]

    # Every prediction, imitation, floor and baseline error, per episode, per pair and pooled, bit for bit.
    assert len(report["pairs"]) == len(every["pairs"]) == 2
    same = without_imitation_alignment(report)
    assert same["pairs"][1]["imitation_cm"] and same["aggregate"]["overall"]["imitation_cm"]  # what is compared
    assert json.dumps(same, sort_keys=True) == json.dumps(without_imitation_alignment(every), sort_keys=True)

    # The rendered pair's alignment is the full render's; the other pair has none, and the averages are over
    # the rendered pair alone.
    first, second = report["pairs"]
    assert first["embedding"] == every["pairs"][0]["embedding"] and second["embedding"] is None
    assert every["pairs"][1]["embedding"] is not None
    mean = first["embedding"]["source_vs_imitation"]["mean"]
    assert report["aggregate"]["embedding"]["source_vs_imitation"] == mean
    assert report["aggregate"]["by_pair"][f"Panda->{TARGET}"]["embedding"] == mean
    assert every["aggregate"]["embedding"]["source_vs_imitation"] != mean

    text = (tmp_path / "report" / "report.md").read_text()
    assert "for 1 of the 2 pairs: source episode(s) 0" in text and "--render all" in text
    assert "for all 2 pairs" in (tmp_path / "all" / "report.md").read_text()
