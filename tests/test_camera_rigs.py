"""Random camera rigs (`rtcn collect --camera-rig random`): each episode's cameras stand where its record says,
render from there, and reproject the gripper to its recorded pixel; a bad rig setting is one line."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from test_camera_labels import SIZE, gripper_pixels
from test_generated_arms import collected

from rtcn.cli.main import main
from rtcn.collect.plan import EpisodeJob
from rtcn.collect.recorder import camera_labels
from rtcn.configs.collect import CollectConfig
from rtcn.data.episodes import EpisodeReader
from rtcn.data.features import (
    CAMERA_KEY_PREFIX,
    EEF_IN_VIEW,
    EEF_PIXEL,
    EXTRINSICS,
    INTRINSICS,
    camera_label_key,
)
from rtcn.errors import RtcnError
from rtcn.policies.tcn.inference import load_tcn, pixel_errors
from rtcn.pretrained import DEFAULT_POLICY
from rtcn.robots import WORKSPACE
from rtcn.sim.cameras import RIG_CAMERAS, draw_rig, rig_record
from rtcn.sim.env import ArmSim


def test_a_random_rig_renders_the_gripper_at_its_recorded_pixel():
    centre = (np.asarray(WORKSPACE.low) + np.asarray(WORKSPACE.high)) / 2
    rig = draw_rig(np.random.default_rng(2), 3, centre)
    with ArmSim("Panda", list(rig), SIZE) as sim:
        sim.reset()
        sim.place_cameras(rig)
        frame = sim.step(centre + [0.05, -0.05, 0.05], -1.0)
        labels = camera_labels(frame.eef_pos, sim.camera_geometry(), SIZE, frame.joint_pos)
        seen = 0
        for cam, spec in rig.items():
            _, extrinsics = sim.camera_geometry()[cam]
            rotation, translation = extrinsics[:3, :3], extrinsics[:3, 3]
            assert np.allclose(-rotation.T @ translation, spec.pos, atol=1e-4)  # it stands where the rig says
            if labels[camera_label_key(cam, EEF_IN_VIEW)][0] < 0.5:
                continue
            seen += 1
            u, v = labels[camera_label_key(cam, EEF_PIXEL)]
            rows, cols = np.nonzero(gripper_pixels(sim, cam))
            assert np.min(np.hypot(cols + 0.5 - u, rows + 0.5 - v)) < 3.0, cam
        assert seen >= 2


RIG_PLAN = ["--robots", "Panda", "--episodes", "2", "--frames", "6", "--image-size", "32", "--seed", "4"]


@pytest.fixture(scope="module")
def rig_collection(tmp_path_factory) -> tuple[Path, dict]:
    """Two Panda episodes, each filmed by a random rig of three cameras; the dataset and its record."""
    root = tmp_path_factory.mktemp("rig") / "rig"
    return root, collected(root, *RIG_PLAN, "--camera-rig", "random")


def test_a_random_rig_collection_records_each_episodes_cameras(rig_collection):
    root, record = rig_collection
    assert record["cameras"] == list(RIG_CAMERAS[:3])
    config = CollectConfig(root=root, repo_id="local/rig", robots=["Panda"], episodes=2, camera_rig="random", seed=4)
    reader = EpisodeReader.open(root)
    rigs = []
    for tracking in record["episode_tracking_cm"]:
        rig = EpisodeJob("Panda", tracking["episode"]).rig(config, tracking["draws"] - 1)
        assert tracking["rig"] == json.loads(json.dumps(rig_record(rig)))
        ep = reader.read(tracking["episode"])
        for cam, spec in rig.items():
            extrinsics = ep.camera_labels[camera_label_key(cam, EXTRINSICS)].reshape(-1, 3, 4)
            centres = -np.einsum("tji,tj->ti", extrinsics[:, :3, :3], extrinsics[:, :3, 3])
            # Each frame's recorded camera: the rig's, moved by the randomizer's jitter (2 cm) at most.
            assert np.abs(centres - spec.pos).max() < 0.021 * np.sqrt(3) + 1e-3
            focal = ep.camera_labels[camera_label_key(cam, INTRINSICS)][:, 1]  # fx, fy, cx, cy
            fovy = np.degrees(2 * np.arctan(32 / 2 / focal))
            assert np.abs(fovy - spec.fovy).max() < 3.01  # and the randomizer's fovy jitter (3 deg)
        rigs.append(rig)
    assert rigs[0] != rigs[1]  # every episode a rig of its own


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--camera-rig", "random", "--cameras-per-episode", "9"], r"--cameras-per-episode must be in 1\.\.6, got 9"),
        (["--camera-rig", "random", "--cameras", "front"], "names its cameras rig0 rig1 rig2; leave out --cameras"),
        (["--camera-rig", "ring"], "--camera-rig"),
    ],
)
def test_a_bad_rig_setting_is_one_line(tmp_path, capsys, flags, message):
    code = main(["collect", "--root", str(tmp_path / "x"), "--repo-id", "local/rig", *flags])
    assert code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and re.search(message, err), err
    with pytest.raises(RtcnError):
        CollectConfig(root=tmp_path, repo_id="local/rig", camera_rig="random", cameras=["front"]).validate()


def _renamed(labels: dict[str, np.ndarray], names: dict[str, str]) -> dict[str, np.ndarray]:
    """`observation.cameras.<cam>.<label>` features with each camera renamed as `names` says."""
    out = {}
    for key, value in labels.items():
        cam, label = key.removeprefix(CAMERA_KEY_PREFIX).split(".", 1)
        out[camera_label_key(names.get(cam, cam), label)] = value
    return out


def test_a_keypoint_reader_reads_a_random_rigs_cameras_as_its_own(rig_collection, tmp_path, capsys):
    """The shipped keypoint reader (front, side, diagonal) reads a rig's rig0..rig2 as its three cameras: the
    numbers of the same frames and recorded cameras handed over under its own names; `rtcn eval` says so in one
    line and records each rig camera's pixel error."""
    root, _ = rig_collection
    episode = EpisodeReader.open(root).read(0)
    runner = load_tcn(DEFAULT_POLICY)
    assert runner.read_cameras(list(episode.images)) == list(RIG_CAMERAS[:3])
    assert runner.camera_map == {"rig0": "front", "rig1": "side", "rig2": "diagonal"}
    reading = runner.read_episode(episode.images, camera_labels=episode.camera_labels)
    own_names = load_tcn(DEFAULT_POLICY)
    assert own_names.read_cameras(["front", "side", "diagonal"]) == ["front", "side", "diagonal"]
    assert own_names.camera_map == {}
    images = {runner.camera_map[cam]: frames for cam, frames in episode.images.items()}
    direct = own_names.read_episode(images, camera_labels=_renamed(episode.camera_labels, runner.camera_map))
    np.testing.assert_array_equal(reading.eef, direct.eef)
    assert set(reading.pixels) == set(RIG_CAMERAS[:3])
    for cam, policy_cam in runner.camera_map.items():
        np.testing.assert_array_equal(reading.pixels[cam], direct.pixels[policy_cam])
    assert set(pixel_errors(reading.pixels, episode.camera_labels)) == set(RIG_CAMERAS[:3])

    out = tmp_path / "eval"
    argv = ["eval", "--policy", str(DEFAULT_POLICY), "--root", str(root), "--out", str(out), "--targets", "Panda"]
    assert main([*argv, "--episodes", "0", "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "it reads rig0 as front, rig1 as side, rig2 as diagonal" in err, err
    (recorded,) = json.loads((out / "metrics.json").read_text())["episodes"]
    errors = pixel_errors(reading.pixels, episode.camera_labels)
    assert recorded["pixel_px"]["rig1"]["median"] == pytest.approx(np.median(errors["rig1"]))
