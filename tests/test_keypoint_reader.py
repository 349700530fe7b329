"""The keypoint reader (`--policy.reader=keypoint`): heatmaps per camera at the recorded eef pixel, xyz by
triangulation through the recorded cameras, trained inside the real lerobot-train loop on a real collection."""

import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
from lerobot.utils.feature_utils import dataset_to_policy_features
from test_tcn_train import SMALL

from rtcn.data.episodes import load_episode
from rtcn.data.features import (
    CAMERA_KEY_PREFIX,
    EEF_PIXEL,
    EXTRINSICS,
    INTRINSICS,
    JOINT_LABEL_NAMES,
    N_ARM_JOINTS,
    camera_label_key,
)
from rtcn.errors import RtcnError
from rtcn.geometry import project
from rtcn.geometry import triangulate as triangulate_np
from rtcn.policies.tcn.configuration_tcn import TCNConfig
from rtcn.policies.tcn.keypoints import reproject, robust_triangulate, triangulate
from rtcn.runs.best_checkpoint import score_checkpoints
from rtcn.runs.checkpoint import load_checkpoint
from rtcn.runs.train import run_training
from rtcn.runs.train_log import read_train_log

KEYPOINT = ["--policy.reader=keypoint", "--policy.scheduler_warmup_steps=10", *SMALL]


def _recorded(episode, label: str) -> torch.Tensor:
    """(T, 2, n) one label of the front and side cameras."""
    return torch.as_tensor(
        np.stack([episode.camera_labels[camera_label_key(cam, label)] for cam in ("front", "side")], axis=1),
        dtype=torch.float64,
    )


def test_torch_triangulation_is_the_geometry_one_and_one_camera_gives_the_point_on_its_ray(tiny_dataset):
    repo_id, root = tiny_dataset
    episode = load_episode(root, 0, repo_id)
    pixels, intr, ext = (_recorded(episode, label) for label in (EEF_PIXEL, INTRINSICS, EXTRINSICS))
    prior = torch.tensor([-0.1, 0.0, 1.0], dtype=torch.float64)
    both = triangulate(pixels, intr, ext, torch.ones(len(pixels), 2, dtype=torch.float64), prior).numpy()
    expected = [triangulate_np(p, k, e.reshape(2, 3, 4)) for p, k, e in zip(pixels, intr, ext, strict=True)]
    np.testing.assert_allclose(both, np.stack(expected), atol=1e-4)
    np.testing.assert_allclose(both, episode.eef_pos, atol=1e-3)

    front_only = torch.tensor([[1.0, 0.0]], dtype=torch.float64).expand(len(pixels), 2)
    on_ray = triangulate(pixels, intr, ext, front_only, prior).numpy()
    reprojected, _ = project(on_ray, intr[:, 0].numpy(), ext[:, 0].numpy())
    np.testing.assert_allclose(reprojected, pixels[:, 0].numpy(), atol=1e-3)  # on the front camera's ray ...
    centre = -ext[0, 0].reshape(3, 4)[:, :3].T @ ext[0, 0].reshape(3, 4)[:, 3]
    ray = (on_ray[0] - centre.numpy()) / np.linalg.norm(on_ray[0] - centre.numpy())
    assert abs(np.dot(prior.numpy() - on_ray[0], ray)) < 1e-3  # ... where it passes nearest the prior


def _look_at(pos: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(12,) world-to-camera extrinsics of a camera at `pos` looking at `target` (OpenCV axes, z up in world)."""
    z = (target - pos) / np.linalg.norm(target - pos)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    rotation = np.stack([x, np.cross(z, x), z])
    return np.concatenate([rotation, -rotation @ pos[:, None]], axis=1).reshape(12)


def test_robust_triangulation_stops_a_disagreeing_view_pulling_the_point():
    """Three cameras: exact pixels give the point either way; one view 20 px off pulls the plain solve, and
    the reprojection-residual reweighting takes most of that pull away; two views are solved as before.
    `reproject` is geometry.project."""
    point = torch.tensor([[0.1, -0.05, 1.0]], dtype=torch.float64)
    target = point[0].numpy()
    ext = torch.as_tensor(
        np.stack([_look_at(target + d, target) for d in ([1.0, 0, 0.3], [0, 1.0, 0.3], [0.7, 0.7, 0.6])])[None]
    )
    intr = torch.tensor([[[100.0, 100.0, 64.0, 64.0]] * 3], dtype=torch.float64)
    pixels = reproject(point, intr, ext)
    expected, _ = project(target, intr[0].numpy(), ext[0].numpy())
    np.testing.assert_allclose(pixels[0].numpy(), expected, atol=1e-9)
    weights, prior = torch.ones(1, 3, dtype=torch.float64), torch.zeros(3, dtype=torch.float64)
    for solve in (triangulate, lambda *a: robust_triangulate(*a, scale_px=4.0)):
        torch.testing.assert_close(solve(pixels, intr, ext, weights, prior), point, atol=1e-3, rtol=0)
    off = pixels.clone()
    off[0, 0, 0] += 20.0
    plain = (triangulate(off, intr, ext, weights, prior) - point).norm()
    robust = (robust_triangulate(off, intr, ext, weights, prior, scale_px=4.0) - point).norm()
    assert robust < 0.25 * plain, (robust, plain)
    two = (off[:, :2], intr[:, :2], ext[:, :2], weights[:, :2], prior)  # two views: the plain solve
    torch.testing.assert_close(robust_triangulate(*two, scale_px=4.0), triangulate(*two))


def test_keypoint_reader_trains_in_lerobot_train_and_reads_pixels(tiny_dataset, tmp_path, monkeypatch):
    """Its loss falls within a few dozen steps; the checkpoint reads positions and per-camera pixels, in one
    encoder pass per frame and camera, the numbers of LeRobot's select_action and of a pass of their own, and the
    held-out scoring reports each camera's pixel error."""
    repo_id, root = tiny_dataset
    overrides = [*KEYPOINT, "--policy.augment=false", "--log_freq=5"]
    out = run_training(root, repo_id, tmp_path / "run", steps=60, batch_size=8, overrides=overrides, quiet=True)
    curves = read_train_log(out / "train.log", 5)
    log = (out / "train.log").read_text()
    assert "pixel_err_front:" in log and "pixel_err_side:" in log
    for name in ("train/loss", "train/reg_loss"):
        values = curves[name][1]
        assert np.mean(values[-3:]) < 0.7 * np.mean(values[:3]), (name, values)

    _, runner = load_checkpoint(out)
    assert runner.reads_keypoints
    episode = load_episode(root, 1, repo_id)
    predicted = runner.predict_eef(episode.images, camera_labels=episode.camera_labels)
    pixels = runner.predict_pixels(episode.images, episode.camera_labels)
    assert predicted.shape == (len(episode), 3) and np.isfinite(predicted).all()
    assert set(pixels) == {"front", "side"} and pixels["side"].shape == (len(episode), 2)
    with pytest.raises(RtcnError, match="lacks observation.cameras.front.intrinsics"):
        runner.predict_eef(episode.images)

    encoded = []  # frames through the encoder's trunk, per call (the encoder itself runs as it is)
    maps = runner.policy.encoder.maps
    monkeypatch.setattr(runner.policy.encoder, "maps", lambda images: encoded.append(len(images)) or maps(images))
    reading = runner.read_episode(episode.images, camera_labels=episode.camera_labels)
    assert sum(encoded) == 2 * len(episode)  # front and side, once each per frame
    batches = list(runner._batches(episode.images, None, episode.camera_labels))
    with torch.no_grad():
        actions = [runner.postprocessor(runner.policy.select_action(batch))[:, :3].numpy() for batch in batches]
        read = [runner.policy.read_keypoints(batch)[1] for batch in batches]
    np.testing.assert_array_equal(reading.eef, np.concatenate(actions).astype(np.float64))
    for cam in ("front", "side"):
        np.testing.assert_array_equal(reading.pixels[cam], np.concatenate([r[cam].numpy() for r in read]))
        np.testing.assert_array_equal(reading.pixels[cam], pixels[cam])

    (score,) = score_checkpoints(out, episodes=[1])
    assert set(score.pixel_median_px) == {"front", "side"}
    assert all(np.isfinite(v) and v > 0 for v in score.pixel_median_px.values())


def test_keypoint_reader_keeps_the_time_contrastive_term_and_trains_its_view_confidence_and_joints(
    tiny_dataset, tmp_path
):
    """Single-view triplets load several frames per sample (the (B, K) path): both terms are computed; with
    `view_confidence` the confidence head trains (its weights leave their start), with `joint_keypoints` the
    joint heatmaps' pixel error on the recorded joint labels is logged, and the checkpoint reads."""
    repo_id, root = tiny_dataset
    overrides = [*KEYPOINT, "--policy.tcn_weight=0.4", "--policy.tcn_loss=triplet", "--log_freq=1"]
    overrides += ["--policy.view_confidence=true", "--policy.joint_keypoints=true"]
    out = run_training(root, repo_id, tmp_path / "run", steps=2, batch_size=4, overrides=overrides, quiet=True)
    lines = [line for line in (out / "train.log").read_text().splitlines() if "tcn_loss:" in line]
    assert len(lines) == 2
    for line in lines:
        tcn, pixel, joint = (
            float(line.split(f"{key}:")[1].split()[0]) for key in ("tcn_loss", "pixel_err_front", "joint_pixel_err")
        )
        assert np.isfinite(tcn) and np.isfinite(pixel) and pixel > 0 and np.isfinite(joint) and joint > 0, line
    _, runner = load_checkpoint(out)
    head = runner.policy.heatmap.log_error
    assert head is not None and head.weight.abs().sum() > 0  # initialised at zero
    assert runner.policy.heatmap.score[-1].out_channels == 1 + N_ARM_JOINTS  # the gripper's heatmap, then the joints'
    episode = load_episode(root, 1, repo_id)
    assert np.isfinite(runner.predict_eef(episode.images, camera_labels=episode.camera_labels)).all()


def test_view_confidence_weighs_the_views_by_their_expected_error():
    """The view expected to be further off pulls the triangulated point less; equal expectations weigh as
    without confidence; the likelihood is lowest where the expected error is the observed one."""
    from rtcn.policies.tcn.keypoints import ViewReading, confidence_loss, view_weights

    in_view = torch.tensor([[2.0, 2.0]])
    present = torch.ones(1, 2)
    plain = view_weights(ViewReading(torch.zeros(1, 2, 2), in_view, None), present)
    same = view_weights(ViewReading(torch.zeros(1, 2, 2), in_view, torch.tensor([[-3.0, -3.0]])), present)
    torch.testing.assert_close(same, plain)
    skewed = view_weights(ViewReading(torch.zeros(1, 2, 2), in_view, torch.tensor([[-4.0, -2.0]])), present)
    assert skewed[0, 0] > 50 * skewed[0, 1] and torch.isclose(skewed.sum(), plain.sum())
    absent = view_weights(ViewReading(torch.zeros(1, 2, 2), in_view, torch.tensor([[-4.0, -2.0]])), present * 0)
    assert torch.equal(absent, torch.zeros(1, 2))
    errors = torch.linspace(-6, 0, 601)
    assert abs(errors[confidence_loss(errors, torch.full_like(errors, 0.05)).argmin()].exp() - 0.05) < 1e-3


def test_keypoint_reader_on_a_dataset_without_camera_labels_is_one_line_naming_them(tiny_dataset):
    """What lerobot-train's policy factory hands the policy: the dataset's own features."""
    repo_id, root = tiny_dataset
    features = LeRobotDatasetMetadata(repo_id, root=root).features
    config = TCNConfig(reader="keypoint", device="cpu")
    config.input_features = dataset_to_policy_features(features)
    config.validate_features()  # the policy's inputs: cameras and targets only, the labels read as recorded
    assert not any(key.startswith(CAMERA_KEY_PREFIX) for key in config.input_features)
    config.check_camera_labels(features)
    with pytest.raises(RtcnError) as err:
        config.check_camera_labels([key for key in features if not key.startswith(CAMERA_KEY_PREFIX)])
    message = str(err.value)
    assert "\n" not in message and "policy.reader=regression" in message
    for cam in ("front", "side"):
        assert camera_label_key(cam, INTRINSICS) in message and camera_label_key(cam, EEF_PIXEL) in message
    # Joint heatmaps need the joint labels (a dataset written before them has the others); weight 0 does without.
    before_joints = [key for key in features if not key.endswith(tuple(JOINT_LABEL_NAMES))]
    joints = TCNConfig(reader="keypoint", device="cpu", joint_keypoints=True)
    joints.input_features = config.input_features
    joints.check_camera_labels(features)
    with pytest.raises(RtcnError, match=r"lacks observation\.cameras\.front\.joint_pixels.*joint_keypoint_weight=0"):
        joints.check_camera_labels(before_joints)
    TCNConfig(reader="keypoint", device="cpu", joint_keypoints=True, joint_keypoint_weight=0).check_camera_labels(
        before_joints
    )
    with pytest.raises(RtcnError, match="policy.joint_keypoints is the keypoint reader's; got reader='regression'"):
        TCNConfig(joint_keypoints=True)


@pytest.mark.parametrize(("backbone", "heads"), [("conv_softargmax", False), ("encdec", False), ("encdec", True)])
def test_the_reader_reads_one_two_or_three_cameras(tmp_path, backbone, heads):
    """Each camera's pixel comes from its own image alone, so any subset of the cameras reads the same pixels for
    the cameras it has; one camera gives the point on its ray, two or three a triangulated one. `heads`: with the
    per-view confidence and the joint heatmaps."""
    from test_tcn_policy import make_policy

    from rtcn.cli.main import main
    from rtcn.data.features import image_key

    cams = ["front", "side", "diagonal"]
    root = tmp_path / "three"
    plan = ["--robots", "UR5e", "--episodes", "1", "--frames", "4", "--image-size", "32", "--cameras", *cams]
    assert main(["collect", "--root", str(root), "--repo-id", "local/three", *plan, "--workers", "1"]) == 0
    episode = load_episode(root, 0, "local/three")
    policy = make_policy(
        cameras=cams, reader="keypoint", backbone=backbone, view_confidence=heads, joint_keypoints=heads
    ).eval()
    batch = {image_key(cam): torch.as_tensor(episode.images[cam]).permute(0, 3, 1, 2) / 255.0 for cam in cams}
    batch |= {key: torch.as_tensor(value) for key, value in episode.camera_labels.items()}
    with torch.no_grad():
        xyz_all, pixels_all = policy.read_keypoints(batch)
        for subset in (["front"], ["side", "diagonal"], cams):
            sub = {k: v for k, v in batch.items() if not k.startswith("observation.images.")}
            sub |= {image_key(cam): batch[image_key(cam)] for cam in subset}
            xyz, pixels = policy.read_keypoints(sub)
            assert set(pixels) == set(subset) and torch.isfinite(xyz).all()
            for cam in subset:
                torch.testing.assert_close(pixels[cam], pixels_all[cam])
            if subset == cams:
                torch.testing.assert_close(xyz, xyz_all)
            if subset == ["front"]:  # one camera: the point on its ray
                labels = (episode.camera_labels[camera_label_key("front", n)] for n in (INTRINSICS, EXTRINSICS))
                reprojected, _ = project(xyz.numpy(), *labels)
                np.testing.assert_allclose(reprojected, pixels["front"].numpy(), atol=1e-2)
