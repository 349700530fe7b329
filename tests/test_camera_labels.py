"""Camera-aware labels: every frame records, per camera, the end-effector's pixel and the camera as rendered
(jitter included). Checked against MuJoCo's own segmentation render and by triangulating back to the
recorded end-effector position."""

import mujoco
import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from rtcn.collect.recorder import camera_labels
from rtcn.data.features import (
    EEF_IN_VIEW,
    EEF_PIXEL,
    EEF_POS,
    EXTRINSICS,
    INTRINSICS,
    JOINT_IN_VIEW,
    JOINT_PIXELS,
    N_ARM_JOINTS,
    camera_label_key,
)
from rtcn.geometry import in_view, project, triangulate
from rtcn.robots import ARM_JOINTS, FIXED_ROBOTS, WORKSPACE
from rtcn.sim.embodiment import draw_link_scales
from rtcn.sim.env import ArmSim
from rtcn.sim.randomization import DomainRandomizer
from rtcn.sim.trajectory import MotionConfig, random_path

CAMERAS = ["front", "side", "diagonal"]
SIZE = 64


def gripper_pixels(sim: ArmSim, camera: str) -> np.ndarray:
    """(H, W) bool: where `camera` sees the gripper now (MuJoCo's segmentation render, rows upright)."""
    model = sim.sim.model._model
    bodies = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in model.geom_bodyid]
    gripper = np.array([name.startswith("gripper0_") for name in bodies])
    seg = sim.sim.render(camera_name=camera, width=SIZE, height=SIZE, depth=False, segmentation=True)[::-1]
    return (seg[..., 0] == mujoco.mjtObj.mjOBJ_GEOM) & gripper[np.maximum(seg[..., 1], 0)]


def assert_joints_on_the_arm(sim: ArmSim, labels: dict[str, np.ndarray], joints: int) -> None:
    """Each camera's joint labels: a slot of the arm's `joints` is in view where its joint projects inside the image,
    and then lies within 1.5 px of a pixel where the camera sees the arm (MuJoCo's segmentation render; a joint's
    anchor lies inside its links); every other slot is 0."""
    anchors = sim.frame().joint_pos
    assert anchors.shape == (joints, 3)
    for cam, (intrinsics, extrinsics) in sim.camera_geometry().items():
        pixels = labels[camera_label_key(cam, JOINT_PIXELS)].reshape(N_ARM_JOINTS, 2)
        shown = labels[camera_label_key(cam, JOINT_IN_VIEW)] > 0.5
        projected, depth = project(anchors, intrinsics, extrinsics)
        assert list(shown[:joints]) == list(in_view(projected, depth, SIZE, SIZE)), cam
        assert not shown[joints:].any() and not pixels[~shown].any() and shown.sum() >= 3, cam
        rows, cols = np.nonzero(sim.robot_pixels(cam))
        for j in np.flatnonzero(shown):
            u, v = pixels[j]
            assert np.min(np.hypot(cols + 0.5 - u, rows + 0.5 - v)) < 1.5, (cam, j, u, v)


@pytest.mark.parametrize(("robot", "scale_seed"), [*((r, None) for r in FIXED_ROBOTS), ("UR5e", 2)])
def test_the_recorded_pixel_lies_on_the_gripper_of_every_arm_under_camera_jitter(robot, scale_seed):
    """The grip site sits between the fingers, at about their tips, so the pixel must fall inside the box the
    gripper's own pixels span, give or take one pixel (a mirrored axis, a flipped row order or a stale camera
    pose puts it tens of pixels away). Procedural arms too (`--embodiment scaled`: every link rescaled). Each
    joint's pixel lies on the arm."""
    scales = None if scale_seed is None else draw_link_scales(np.random.default_rng(scale_seed))
    with ArmSim(robot, CAMERAS, SIZE, link_scales=scales) as sim:
        frame = sim.reset()
        randomizer = DomainRandomizer(sim.sim, CAMERAS, seed=3)
        targets, grip = random_path(frame.eef_pos, 8, 20, WORKSPACE, np.random.default_rng(3), MotionConfig())
        for t in range(8):
            randomizer.randomize()  # the camera jitter moves every camera every frame
            frame = sim.step(targets[t], grip[t])
            if t % 4 != 3:
                continue
            labels = camera_labels(frame.eef_pos, sim.camera_geometry(), SIZE, frame.joint_pos)
            for cam in CAMERAS:
                rows, cols = np.nonzero(gripper_pixels(sim, cam))
                u, v = labels[camera_label_key(cam, EEF_PIXEL)]
                assert labels[camera_label_key(cam, EEF_IN_VIEW)][0] == 1.0
                assert cols.min() - 1 <= u <= cols.max() + 2 and rows.min() - 1 <= v <= rows.max() + 2, (cam, t, u, v)
            assert_joints_on_the_arm(sim, labels, ARM_JOINTS[robot])


def test_the_cameras_are_recorded_as_jittered_not_as_nominal():
    """Two frames of one randomized episode see the front camera at two poses and fields of view."""
    with ArmSim("Panda", ["front"], SIZE) as sim:
        frame = sim.reset()
        randomizer = DomainRandomizer(sim.sim, ["front"], seed=0)
        seen = []
        for _ in range(2):
            randomizer.randomize()
            frame = sim.step(frame.eef_pos, -1.0)
            seen.append(sim.camera_geometry()["front"])
    (k0, e0), (k1, e1) = seen
    assert not np.allclose(e0, e1) and not np.allclose(k0[:2], k1[:2])


def test_triangulating_the_recorded_pixels_gives_back_the_end_effector(tiny_dataset):
    """Every frame of every arm of a real collection: the two cameras' recorded pixels, read back through
    LeRobotDataset and triangulated through the recorded cameras, land within a millimetre of eef_pos."""
    repo_id, root = tiny_dataset
    ds = LeRobotDataset(repo_id, root=root)
    columns = ds.hf_dataset.with_format("numpy")
    eef = np.stack(columns[EEF_POS])
    pixels, intrinsics, extrinsics = (
        np.stack([np.stack(columns[camera_label_key(cam, label)]) for cam in ("front", "side")], axis=1)
        for label in (EEF_PIXEL, INTRINSICS, EXTRINSICS)
    )
    assert len(eef) == ds.num_frames and pixels.shape == (ds.num_frames, 2, 2)
    back = np.stack(
        [triangulate(p, k, e.reshape(-1, 3, 4)) for p, k, e in zip(pixels, intrinsics, extrinsics, strict=True)]
    )
    assert np.abs(back - eef).max() < 1e-3
    reprojected, depth = project(eef[:, None], intrinsics, extrinsics)
    assert np.all(depth > 0) and np.abs(reprojected - pixels).max() < 1e-2
