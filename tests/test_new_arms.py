"""The arms after robosuite's six (robosuite-models' Arx5 and VX300S): they collect, validate and replay like
the others, reach the shared workspace box, and Arx5's two-command UMI gripper follows rtcn's one command.
(Their camera labels: tests/test_camera_labels.py, which covers every arm of rtcn.robots.ROBOTS.)"""

import itertools
import json

import numpy as np
import pytest

from rtcn.cli.main import main
from rtcn.data.episodes import load_episode
from rtcn.data.validate import validate_dataset
from rtcn.robots import ARM_JOINTS, DEFAULT_ROBOTS, FIXED_ROBOTS, OWN_GRIPPERS, WORKSPACE, robot_index
from rtcn.sim.env import ArmSim
from rtcn.sim.trajectory import min_jerk

NEW_ARMS = list(FIXED_ROBOTS[len(DEFAULT_ROBOTS) :])  # Generated, after them, is a new arm per episode


def test_the_new_arms_follow_robosuites_six_in_robots():
    """Appended, so every dataset written before keeps its robot indices; the defaults stay the six."""
    assert NEW_ARMS == ["Arx5", "VX300S"] and DEFAULT_ROBOTS == ("Panda", "Sawyer", "IIWA", "Jaco", "Kinova3", "UR5e")


def test_the_new_arms_collect_a_valid_dataset(new_arms_dataset):
    repo_id, root = new_arms_dataset
    assert validate_dataset(root).problems == []
    meta = json.loads((root / "meta" / "rtcn_collection.json").read_text())
    assert meta["arm_joints"] == {"Arx5": 6, "VX300S": 6}
    for episode, robot in enumerate(NEW_ARMS):
        ep = load_episode(root, episode, repo_id=repo_id)
        assert ep.robot == robot and robot_index(robot) == len(DEFAULT_ROBOTS) + episode
        # One state layout for every arm: the 6 joints fill slots 0-5, slot 6 stays 0; one action per frame.
        assert ep.state.shape == (10, 8) and np.all(ep.state[:, ARM_JOINTS[robot] : 7] == 0.0)
        assert np.ptp(ep.state[:, : ARM_JOINTS[robot]], axis=0).max() > 1e-3, f"{robot}'s joints did not move"
        assert ep.action.shape == (10, 4)
        assert np.linalg.norm(ep.action[:, :3] - ep.eef_pos, axis=1).mean() < 0.02


def test_a_new_arm_replays_another_new_arms_episode(new_arms_dataset, tmp_path, capsys):
    _, root = new_arms_dataset
    assert main(["replay", "--root", str(root), "--episode", "0", "--robot", "VX300S", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["source_robot"] == "Arx5" and summary["target_robot"] == "VX300S"
    assert (tmp_path / "replay_ep000_Arx5_on_VX300S.mp4").stat().st_size > 0
    assert summary["tracking_error_cm"]["mean"] < 3.0, summary


@pytest.mark.parametrize("robot", NEW_ARMS)
def test_a_new_arm_reaches_every_corner_of_the_workspace_box_and_works_its_gripper(robot):
    """Gripper held down, unrendered: each corner approached from home over 1 s and held 1 s (at robosuite's
    own placement VX300S missed them by 9-18 cm). Then the gripper closes on rtcn's one command (Arx5's UMI
    gripper takes one command per finger)."""
    with ArmSim(robot, [], 32, render=False) as sim:
        assert sim.gripper == OWN_GRIPPERS[robot]
        misses = {}
        for corner in itertools.product(*zip(WORKSPACE.low, WORKSPACE.high, strict=True)):
            frame = sim.reset()
            start, held, corner = frame.eef_pos.astype(np.float64), frame.eef_quat, np.asarray(corner)
            for s in np.concatenate([min_jerk(np.arange(1, 21) / 20), np.ones(20)]):
                frame = sim.step(start + s * (corner - start), -1.0)
            misses[tuple(corner)] = float(np.linalg.norm(frame.eef_pos - corner) * 100)
            assert abs(np.dot(frame.eef_quat, held)) > 0.99, (corner, "gripper no longer held as at home")
        assert max(misses.values()) < 1.0, misses
        opened = frame.state[7]
        for _ in range(10):
            frame = sim.step(frame.eef_pos, 1.0)
        assert abs(frame.state[7] - opened) > 0.3, (opened, frame.state[7])
