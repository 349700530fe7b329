"""Generated arms (`rtcn collect --embodiment random`, robot Generated): each builds in robosuite, follows a path
under rtcn's OSC, and its recorded labels land on its gripper; a collection of them is a valid dataset whose
records rebuild every arm; `--embodiment mix` keeps its shares."""

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from test_camera_labels import SIZE, assert_joints_on_the_arm, gripper_pixels

from rtcn.cli.main import main
from rtcn.collect.plan import EpisodeJob
from rtcn.collect.recorder import camera_labels
from rtcn.configs.collect import MIX_BLOCK, CollectConfig
from rtcn.data.episodes import EpisodeReader
from rtcn.data.features import EEF_PIXEL, camera_label_key
from rtcn.data.layout import COLLECTION_PATH
from rtcn.data.validate import validate_dataset
from rtcn.errors import RtcnError
from rtcn.path_following import path_fault
from rtcn.robots import GENERATED, WORKSPACE
from rtcn.sim.arm_design import ArmDesign, draw_arm_design
from rtcn.sim.env import ArmSim
from rtcn.sim.trajectory import random_path

FPS = 20
SEEDS = {5: 11, 6: 1, 7: 0}  # a design of each joint count (draw_arm_design(default_rng(seed)).joints)


def collected(root: Path, *flags: str) -> dict:
    """`rtcn collect` of these flags into `root`, one worker, checked with `rtcn validate`'s checks; its record."""
    assert main(["collect", "--root", str(root), "--repo-id", f"local/{root.name}", *flags, "--workers", "1"]) == 0
    assert validate_dataset(root).ok
    return json.loads((root / COLLECTION_PATH).read_text())


@pytest.mark.parametrize("joints", sorted(SEEDS))
def test_a_generated_arm_follows_a_path_and_its_labels_land_on_its_gripper(joints):
    design = draw_arm_design(np.random.default_rng(SEEDS[joints]))
    assert design.joints == joints
    with ArmSim(GENERATED, ["front", "side"], SIZE, FPS, arm_design=design) as sim:
        frame = sim.reset()
        centre = (np.asarray(WORKSPACE.low) + np.asarray(WORKSPACE.high)) / 2
        assert np.linalg.norm(frame.eef_pos - centre) < 0.01  # home: solved to the workspace's centre
        z_axis = sim.sim.data.site_xmat[sim._eef_site].reshape(3, 3)[:, 2]
        assert z_axis[2] < -0.99  # gripper down
        assert np.count_nonzero(frame.state[:7]) <= joints  # slots past the arm's joints stay 0
        targets, grip = random_path(frame.eef_pos, 40, FPS, WORKSPACE, np.random.default_rng(3))
        achieved = []
        for t in range(len(targets)):
            frame = sim.step(targets[t], grip[t])
            achieved.append(frame.eef_pos)
        assert path_fault(np.asarray(achieved), targets, FPS) is None
        labels = camera_labels(frame.eef_pos, sim.camera_geometry(), SIZE, frame.joint_pos)
        assert_joints_on_the_arm(sim, labels, joints)
        for cam in sim.cameras:
            u, v = labels[camera_label_key(cam, EEF_PIXEL)]
            rows, cols = np.nonzero(gripper_pixels(sim, cam))
            assert len(rows), f"{cam} does not see the gripper"
            assert np.min(np.hypot(cols + 0.5 - u, rows + 0.5 - v)) < 3.0, cam  # within 3 px of a gripper pixel


def test_generated_without_a_design_is_one_line():
    with pytest.raises(RtcnError, match="new arm every episode.*choose an arm of Panda"):
        ArmSim(GENERATED, [], 32)
    with pytest.raises(RtcnError, match="builds robot Generated, not Panda"):
        ArmSim("Panda", [], 32, render=False, arm_design=draw_arm_design(np.random.default_rng(0)))


def test_a_design_record_round_trips_and_names_a_bad_one():
    design = draw_arm_design(np.random.default_rng(4))
    assert ArmDesign.from_record(json.loads(json.dumps(design.record()))) == design
    with pytest.raises(RtcnError, match="not a generated arm's design"):
        ArmDesign.from_record({"links": [{"kind": "yaw"}]})


def test_collected_generated_arms_are_a_valid_dataset_that_rebuilds_them(tmp_path):
    root = tmp_path / "generated"
    plan = ["--robots", "Panda", "--embodiment", "random", "--episodes", "2", "--frames", "12", "--image-size", "32"]
    record = collected(root, *plan)
    reader = EpisodeReader.open(root)
    assert reader.index.robots == (GENERATED, GENERATED)  # the frames name the arm they show
    config = CollectConfig(root=root, repo_id="local/generated", robots=["Panda"], episodes=2, embodiment="random")
    for episode in record["episode_tracking_cm"]:
        assert episode["arm"] == GENERATED and episode["robot"] == "Panda"  # the plan's slot, kept for resumes
        arm = EpisodeJob("Panda", episode["episode"]).arm(config, episode["draws"] - 1)
        assert ArmDesign.from_record(episode["arm_design"]) == arm.design  # the record rebuilds the arm
        assert episode["gripper"] == arm.design.gripper
    designs = [json.dumps(e["arm_design"]) for e in record["episode_tracking_cm"]]
    assert len(set(designs)) == 2  # an arm of its own per episode


def test_mix_keeps_its_shares_and_each_draw_its_kind():
    config = CollectConfig(root=Path("."), repo_id="local/mix", robots=["Panda", "UR5e"], episodes=30, embodiment="mix")
    jobs = [EpisodeJob(robot, ep) for robot in config.robots for ep in range(config.episodes)]
    for start in range(0, len(jobs), len(MIX_BLOCK)):  # every block of three episodes: one of each
        assert Counter(job.embodiment(config) for job in jobs[start : start + 3]) == Counter(MIX_BLOCK)
    orders = {tuple(job.embodiment(config) for job in jobs[s : s + 3]) for s in range(0, len(jobs), 3)}
    assert len(orders) == 6  # in every order
    job = next(job for job in jobs if job.embodiment(config) == "random")
    first, redrawn = job.arm(config), job.arm(config, draw=1)
    assert first.robot == redrawn.robot == GENERATED and first.design != redrawn.design
    own = next(job for job in jobs if job.embodiment(config) == "own").arm(config)
    assert (own.link_scales, own.design) == (None, None)
    assert EpisodeJob(GENERATED, 0).embodiment(CollectConfig(root=Path("."), repo_id="local/g")) == "random"
