"""The collector against the real simulator, renderer and LeRobotDataset."""

import json

import numpy as np
import pytest
from conftest import TINY_FRAMES, TINY_REPO_ID, collect_tiny
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from rtcn.data.episodes import load_episode
from rtcn.data.features import ACTION, EEF_POS, EEF_QUAT, ROBOT_INDEX, STATE
from rtcn.data.layout import read_collection
from rtcn.data.validate import validate_dataset
from rtcn.robots import DEFAULT_ROBOTS, robot_from_task
from rtcn.workers import worker_count


def test_tiny_dataset_loads_with_lerobot(tiny_dataset):
    repo_id, root = tiny_dataset
    ds = LeRobotDataset(repo_id, root=root)
    assert ds.num_episodes == len(DEFAULT_ROBOTS)
    assert ds.num_frames == len(DEFAULT_ROBOTS) * TINY_FRAMES
    assert ds.fps == 20
    item = ds[0]
    for cam in ("front", "side"):
        assert item[f"observation.images.{cam}"].shape == (3, 64, 64)
    assert item[STATE].shape == (8,) and item[STATE].dtype.is_floating_point
    assert item[EEF_POS].shape == (3,)
    assert item[EEF_QUAT].shape == (4,)
    assert item[ACTION].shape == (4,)
    for ep in range(ds.num_episodes):
        first = ds.meta.episodes[ep]["dataset_from_index"]
        frame = ds[first]
        assert robot_from_task(frame["task"]) == DEFAULT_ROBOTS[int(frame[ROBOT_INDEX])] == DEFAULT_ROBOTS[ep]


def test_collection_meta_records_config_and_tracking(tiny_dataset):
    _, root = tiny_dataset
    meta = json.loads((root / "meta" / "rtcn_collection.json").read_text())
    assert meta["robots"] == list(DEFAULT_ROBOTS)
    assert meta["controller"]["input_type"] == "absolute" and meta["controller"]["input_ref_frame"] == "world"
    assert set(meta["tracking_error_cm"]) == set(DEFAULT_ROBOTS)
    assert meta["arm_joints"] == {"Panda": 7, "Sawyer": 7, "IIWA": 7, "Jaco": 7, "Kinova3": 7, "UR5e": 6}
    assert meta["mesh_detail"] == "simplified"  # the default, recorded for the card and for merges


@pytest.mark.parametrize("robot", DEFAULT_ROBOTS)
def test_state_fills_the_arm_joint_slots_and_pads_the_rest(tiny_dataset, robot):
    """One state shape for every arm: UR5e's 6 joints fill slots 0-5 and slot 6 stays 0; 7-joint arms fill all."""
    _, root = tiny_dataset
    ep = load_episode(root, DEFAULT_ROBOTS.index(robot))
    meta = json.loads((root / "meta" / "rtcn_collection.json").read_text())
    joints, n = ep.state[:, :7], meta["arm_joints"][robot]
    assert ep.state.shape == (TINY_FRAMES, 8)
    assert np.ptp(joints[:, :n], axis=0).max() > 1e-3, f"{robot}'s joints did not move"
    assert np.all(joints[:, n:] == 0.0)
    assert np.all((ep.state[:, 7] >= 0) & (ep.state[:, 7] <= 1))


@pytest.mark.parametrize("episode", range(len(DEFAULT_ROBOTS)))
def test_episode_moves_and_tracks_its_absolute_commands(tiny_dataset, episode):
    _, root = tiny_dataset
    ep = load_episode(root, episode)
    assert ep.robot == DEFAULT_ROBOTS[episode]
    span = np.linalg.norm(ep.eef_pos.max(0) - ep.eef_pos.min(0))
    assert span > 0.02, f"{ep.robot} moved only {span * 100:.1f} cm"
    # Commands are absolute world-frame targets: they sit on the achieved path, within tracking error.
    gap = np.linalg.norm(ep.action[:, :3] - ep.eef_pos, axis=1)
    assert gap.mean() < 0.02


def _frame_change(images: np.ndarray) -> float:
    return float(np.abs(images[1:].astype(float) - images[:-1].astype(float)).mean() / 255)


def test_every_frame_randomization_changes_images_and_none_does_not(tiny_dataset, tmp_path):
    _, root = tiny_dataset
    randomized = load_episode(root, 0).images["front"]
    _, plain_root = collect_tiny(tmp_path / "plain", robots=["Panda"], frames=6, randomize="none")
    plain = load_episode(plain_root, 0).images["front"]
    assert _frame_change(randomized) > 0.05
    assert _frame_change(plain) < 0.02


def test_same_seed_same_actions_and_images(tmp_path):
    runs = [collect_tiny(tmp_path / f"run{i}", robots=["Jaco"], frames=5, seed=7)[1] for i in range(2)]
    a, b = (load_episode(r, 0) for r in runs)
    np.testing.assert_array_equal(a.action, b.action)
    np.testing.assert_array_equal(a.images["side"], b.images["side"])
    other = load_episode(collect_tiny(tmp_path / "other", robots=["Jaco"], frames=5, seed=8)[1], 0)
    assert not np.allclose(a.action, other.action)


def test_two_workers_give_one_dataset_with_the_same_episodes(tmp_path, tiny_dataset):
    _, root = collect_tiny(tmp_path / "par", robots=["Panda", "IIWA"], workers=2)
    ds = LeRobotDataset("local/rtcn_tiny", root=root)
    assert ds.num_episodes == 2
    par = [load_episode(root, i) for i in range(2)]
    assert [e.robot for e in par] == ["Panda", "IIWA"]
    # Per-episode seeds do not depend on the worker split: same actions as the single-process collection.
    serial = load_episode(tiny_dataset[1], DEFAULT_ROBOTS.index("IIWA"))
    np.testing.assert_array_equal(par[1].action, serial.action)


def test_unset_workers_is_the_count_the_eval_would_take_and_is_recorded(tmp_path):
    """`--workers` unset: one process per core, at most AUTO_WORKERS, never more than the episodes (the eval's
    rule, rtcn.workers.worker_count); meta/rtcn_collection.json records the count that ran, not the unset value."""
    _, root = collect_tiny(
        tmp_path / "auto", robots=["Panda"], frames=2, image_size=32, cameras=["front"], workers=None
    )
    assert read_collection(root)["workers"] == worker_count(None, 1) == 1


@pytest.fixture(scope="module")
def every_third_frame(tmp_path_factory):
    """Panda x 10 frames, cameras front + side + diagonal, randomized every 3 frames."""
    root = tmp_path_factory.mktemp("every3") / "dataset"
    cameras = ["front", "side", "diagonal"]
    _, root = collect_tiny(root, robots=["Panda"], frames=10, cameras=cameras, randomize="every:3")
    return root


def test_every_n_randomization_redraws_the_scene_on_every_nth_frame_only(every_third_frame):
    ep = load_episode(every_third_frame, 0)
    redrawn = [2, 5, 8]  # transitions into frames 3, 6 and 9: frame % 3 == 0
    for cam in ep.cameras:
        change = np.abs(np.diff(ep.images[cam].astype(float), axis=0)).mean(axis=(1, 2, 3)) / 255
        kept = np.delete(change, redrawn)
        # A redraw changes every colour, the lights and the camera pose; in between only the arm moves.
        assert change[redrawn].min() > 0.08 and kept.max() < 0.05, (cam, change.round(3))


def test_diagonal_camera_renders_a_view_of_its_own(every_third_frame):
    ep = load_episode(every_third_frame, 0)
    diagonal = ep.images["diagonal"].astype(float)
    assert diagonal.shape == (10, 64, 64, 3)
    assert diagonal.std() > 20  # a rendered scene, not a blank frame
    for other in ("front", "side"):  # same scene and moment, another viewpoint
        assert np.abs(diagonal - ep.images[other]).mean() / 255 > 0.08, other


def test_fps_sets_the_dataset_rate_and_the_path_timing(tiny_dataset, tmp_path):
    """At --fps 10 a frame is 0.1 s: the dataset says so, and the same seed's path (speeds in m/s, durations
    in s) passes at frame k where tiny_dataset's 20 fps Panda episode is at frame 2k + 1 (the same moment)."""
    _, root = collect_tiny(tmp_path / "fps10", robots=["Panda"], frames=10, fps=10, cameras=["front"], randomize="none")
    ds = LeRobotDataset(TINY_REPO_ID, root=root)
    assert ds.fps == 10 and ds.meta.features["observation.images.front"]["info"]["video.fps"] == 10
    np.testing.assert_allclose(np.asarray(ds.hf_dataset["timestamp"]), np.arange(10) / 10, atol=1e-6)
    slow, fast = load_episode(root, 0), load_episode(tiny_dataset[1], DEFAULT_ROBOTS.index("Panda"))
    assert (slow.fps, fast.fps) == (10, 20)
    # Commanded and achieved (the simulator steps 1 / fps per frame) paths alike; within a segment's rounding
    # to whole frames, while frame-by-frame the two paths are centimetres apart.
    for ten, twenty in ((slow.action[:, :3], fast.action[:, :3]), (slow.eef_pos, fast.eef_pos)):
        assert np.linalg.norm(ten - twenty[1::2], axis=1).max() < 0.01
        assert np.linalg.norm(ten - twenty[:10], axis=1).max() > 0.03


def test_h264_collection_reads_back_like_the_default_codec(tmp_path, tiny_dataset):
    """`--vcodec h264`: LeRobot records the codec, and the frames decode to the same scene as AV1's."""
    _, root = collect_tiny(tmp_path / "h264", robots=["Panda"], vcodec="h264")
    info = json.loads((root / "meta" / "info.json").read_text())
    assert {ft["info"]["video.codec"] for ft in info["features"].values() if ft["dtype"] == "video"} == {"h264"}
    h264, av1 = load_episode(root, 0), load_episode(tiny_dataset[1], DEFAULT_ROBOTS.index("Panda"))
    np.testing.assert_array_equal(h264.action, av1.action)
    # Two lossy codecs of the same rendered frames: close, not equal.
    assert np.abs(h264.images["front"].astype(float) - av1.images["front"]).mean() < 8


def test_unknown_vcodec_names_the_valid_ones(tmp_path):
    from rtcn.configs.collect import CollectConfig
    from rtcn.errors import RtcnError

    with pytest.raises(RtcnError, match="'vp9'.*libsvtav1, h264, hevc"):
        CollectConfig(root=tmp_path / "x", repo_id="local/x", vcodec="vp9").validate()


def test_mixed_grippers_put_other_arms_grippers_on_an_arm(tmp_path):
    """`--grippers mixed`: the per-episode draw follows the seed, is recorded per episode, and the arm really
    carries that gripper (its grip site drives the recorded end-effector position)."""
    from rtcn.collect.plan import EpisodeJob
    from rtcn.configs.collect import CollectConfig
    from rtcn.data.locate import read_collection
    from rtcn.robots import GRIPPERS, OWN_GRIPPERS

    config = CollectConfig(root=tmp_path / "mixed", repo_id="local/x", robots=["Panda"], episodes=6, grippers="mixed")
    drawn = [EpisodeJob("Panda", ep).gripper(config) for ep in range(6)]
    assert drawn == [EpisodeJob("Panda", ep).gripper(config) for ep in range(6)]
    assert set(drawn) <= set(GRIPPERS) and len(set(drawn)) > 1
    ep = next(i for i, g in enumerate(drawn) if g != OWN_GRIPPERS["Panda"])
    _, root = collect_tiny(tmp_path / "one", robots=["Panda"], episodes=ep + 1, frames=3, grippers="mixed")
    records = read_collection(root)["episode_tracking_cm"]
    assert [r["gripper"] for r in records] == drawn[: ep + 1]
    own = load_episode(collect_tiny(tmp_path / "own", robots=["Panda"], episodes=ep + 1, frames=3)[1], ep)
    other = load_episode(root, ep)
    np.testing.assert_array_equal(own.action[:, 3], other.action[:, 3])  # the same plan's gripper commands
    # Another gripper, another grip site: the path starts from another home position.
    assert np.linalg.norm(own.eef_pos[0] - other.eef_pos[0]) > 0.01


def test_scaled_embodiment_gives_every_episode_an_arm_of_its_own(tmp_path):
    """`--embodiment scaled`: each episode's links rescaled from its seed and recorded; the dataset validates
    (its camera labels included) and the arm moves differently from the unscaled one on the same path."""
    params = dict(robots=["Panda"], episodes=2, frames=6, image_size=32, cameras=["front"])
    _, scaled = collect_tiny(tmp_path / "scaled", embodiment="scaled", **params)
    _, plain = collect_tiny(tmp_path / "plain", **params)
    assert validate_dataset(scaled).ok, validate_dataset(scaled).problems
    records = json.loads((scaled / "meta" / "rtcn_collection.json").read_text())["episode_tracking_cm"]
    first, second = (r["link_scales"] for r in records)
    assert len(first) == len(second) > 5 and first != second
    assert all(0.75 <= s <= 1.3 for s in first + second)
    assert (
        "link_scales" not in json.loads((plain / "meta" / "rtcn_collection.json").read_text())["episode_tracking_cm"][0]
    )
    assert not np.allclose(load_episode(scaled, 0).state, load_episode(plain, 0).state)
