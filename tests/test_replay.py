"""Replay of recorded world-frame paths, on the same arm and across arms."""

import gc
import json
import weakref
from pathlib import Path

import numpy as np
import pytest

from rtcn.cli.main import main
from rtcn.cli.replay import replay_episode
from rtcn.data.episodes import load_episode
from rtcn.data.index import read_index
from rtcn.metrics import error_stats_cm
from rtcn.sim.env import ArmSim
from rtcn.sim.lead import CONTROLLER_LEAD_FRAMES
from rtcn.sim.replay import SimPool, replay_trajectory, settle

RESULTS = Path(__file__).resolve().parent.parent / "docs" / "RESULTS.md"
# The documented figures are of 400-frame paths through the whole workspace box (benchmarks/controller_lag.py);
# a 20-frame tiny episode starts right after the settle move and is too short to average the same way, so it
# may track up to this many times worse and still agree with them.
MEAN_MARGIN, P95_MARGIN = 3.0, 2.0


def documented_tracking_cm() -> dict[str, tuple[float, float]]:
    """robot -> (mean, p95) tracking error in cm at its lead, from docs/RESULTS.md's "Controller lag" tables
    (every arm's, and those of arms measured on their own since, as the added ones), the figures the leads in
    rtcn.sim.lead were measured with."""
    documented = {}
    for section in RESULTS.read_text().split("<!-- BEGIN results Controller lag")[1:]:
        section = section.split("<!-- END", 1)[0]
        rows = [[c.strip() for c in line.strip("|").split("|")] for line in section.splitlines() if line[:1] == "|"]
        header, body = rows[0], rows[2:]
        mean, p95 = header.index("mean (cm), lead tau"), header.index("p95 (cm), lead tau")
        documented |= {row[0]: (float(row[mean]), float(row[p95])) for row in body}
    return documented


@pytest.mark.parametrize("dataset", ["tiny_dataset", "new_arms_dataset"])
def test_replay_on_own_robot_tracks_as_results_md_documents(dataset, request, tmp_path):
    """Every arm replaying its own recorded path at its default lead tracks it as docs/RESULTS.md says it
    does, within the stated margins (the test once allowed 2 cm mean, five to twenty-five times the figures)."""
    repo_id, root = request.getfixturevalue(dataset)
    documented = documented_tracking_cm()
    index = read_index(root, repo_id)
    assert set(documented) == set(CONTROLLER_LEAD_FRAMES) and set(index.robots) <= set(documented)
    first = index.robots[0]
    summary = replay_episode(root, 0, first, tmp_path, show_progress=False)
    assert summary["source_robot"] == first
    assert (tmp_path / f"replay_ep000_{first}_on_{first}.mp4").stat().st_size > 0
    measured = {first: summary["tracking_error_cm"]}
    for episode, robot in enumerate(index.robots):
        if robot not in measured:
            ep = load_episode(root, episode, repo_id=repo_id)
            result = replay_trajectory(robot, ep.eef_pos, ep.action[:, 3], [], index.image_size, fps=ep.fps)
            measured[robot] = error_stats_cm(result.achieved, ep.eef_pos)
    for robot in index.robots:
        mean, p95 = documented[robot]
        got = measured[robot]
        assert got["mean"] <= MEAN_MARGIN * mean and got["p95"] <= P95_MARGIN * p95, (robot, got, (mean, p95))


def test_replay_cli_prints_json_for_another_arm(tiny_dataset, tmp_path, capsys):
    _, root = tiny_dataset
    assert main(["replay", "--root", str(root), "--episode", "1", "--robot", "Jaco", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["source_robot"] == "Sawyer" and summary["target_robot"] == "Jaco"
    assert summary == json.loads((tmp_path / "replay_ep001_Sawyer_on_Jaco.json").read_text())
    # The printed errors are Jaco's achieved path against Sawyer's recorded one (rendering moves no joint, so
    # the same replay without cameras reproduces them), not against the led path Jaco was commanded.
    ep = load_episode(root, 1)
    unrendered = replay_trajectory("Jaco", ep.eef_pos, ep.action[:, 3], [], 64, fps=ep.fps)
    assert summary["tracking_error_cm"] == pytest.approx(error_stats_cm(unrendered.achieved, ep.eef_pos))
    assert summary["lead_frames"] == CONTROLLER_LEAD_FRAMES["Jaco"]


def test_replay_source_action_replays_the_commands_not_the_achieved_path(tiny_dataset, tmp_path, capsys):
    """`--source action` drives the arm with the recorded action column: on the recording arm (deterministic
    physics) that reproduces the recorded path (the default lead for `action` is 0: the commands already lead
    the path by the arm's lag); `pos` commands the achieved path, which at lead 0 the arm follows with its
    usual lag."""
    _, root = tiny_dataset
    argv = ["replay", "--root", str(root), "--episode", "0", "--robot", "Panda", "--out", str(tmp_path / "action")]
    assert main([*argv, "--source", "action"]) == 0
    commands = json.loads(capsys.readouterr().out)
    assert commands["source"] == "action" and commands["lead_frames"] == 0.0
    assert commands["tracking_error_cm"]["max"] < 0.01, commands["tracking_error_cm"]
    achieved = replay_episode(root, 0, "Panda", tmp_path / "pos", show_progress=False, lead=0.0)
    assert achieved["source"] == "pos"
    assert achieved["tracking_error_cm"]["mean"] > 0.1, achieved["tracking_error_cm"]


def test_lead_zero_is_the_replay_without_compensation_and_the_default_lowers_the_error(tiny_dataset, tmp_path, capsys):
    """`rtcn replay --lead 0` commands the recorded path as it is, frame for frame: the numbers are those of
    the arm stepped through the path by hand (the replay before lag compensation existed). By default the arm
    is commanded its measured lead ahead, and tracks the recorded Sawyer episode closer."""
    _, root = tiny_dataset
    ep = load_episode(root, 1)  # the tiny dataset's Sawyer episode
    assert ep.robot == "Sawyer"
    targets, gripper = np.asarray(ep.eef_pos, dtype=np.float64), ep.action[:, 3]
    with ArmSim("Sawyer", [], 64, ep.fps, render=False) as sim:
        settle(sim, targets[0], gripper[0], ep.fps)
        by_hand = np.array([sim.step(targets[t], gripper[t]).eef_pos for t in range(len(targets))])
    np.testing.assert_array_equal(
        replay_trajectory("Sawyer", targets, gripper, [], fps=ep.fps, lead=0).achieved, by_hand
    )

    runs = {}
    for name, flags in (("off", ["--lead", "0"]), ("default", [])):
        argv = ["replay", "--root", str(root), "--episode", "1", "--robot", "Sawyer", "--out", str(tmp_path / name)]
        assert main([*argv, *flags]) == 0
        runs[name] = json.loads(capsys.readouterr().out)
    assert runs["off"]["lead_frames"] == 0.0
    assert runs["off"]["tracking_error_cm"] == error_stats_cm(by_hand, ep.eef_pos)
    assert runs["default"]["lead_frames"] == CONTROLLER_LEAD_FRAMES["Sawyer"]
    off, on = runs["off"]["tracking_error_cm"], runs["default"]["tracking_error_cm"]
    assert on["mean"] < 0.8 * off["mean"], (on, off)


def test_replay_trajectory_without_cameras_follows_a_line():
    line = np.linspace([-0.15, -0.1, 1.0], [0.0, 0.1, 1.1], 30)
    result = replay_trajectory("IIWA", line, cameras=[])
    assert result.images == {}
    assert np.linalg.norm(result.achieved - line, axis=1).mean() < 0.02


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--episode", "99", "--robot", "Panda"], "episode 99 is out of range"),
        (["--episode", "0", "--robot", "UR5"], "unknown robot 'UR5'"),
        (["--episode", "0", "--robot", "Panda", "--lead", "-1"], "lead must be a finite number of frames >= 0"),
    ],
)
def test_replay_bad_input_gives_one_line_error(tiny_dataset, tmp_path, capsys, argv, expected):
    _, root = tiny_dataset
    assert main(["replay", "--root", str(root), "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and len(err.splitlines()) == 1


def test_replay_of_a_folder_that_is_no_dataset(tmp_path, capsys):
    assert main(["replay", "--root", str(tmp_path), "--episode", "0", "--robot", "Panda"]) == 2
    assert "is not a LeRobot dataset" in capsys.readouterr().err


def test_settle_renders_nothing_and_changes_nothing_after():
    """The settle before a replay runs with the cameras off: the same physics, and the frames after it are the
    images a sim that rendered all along shows."""
    target = np.array([-0.05, 0.05, 1.0])
    runs = []
    for cameras_off in (False, True):
        with ArmSim("Panda", ["front"], 48) as sim:
            if cameras_off:
                with sim.cameras_off():
                    inside = sim.step(target, -1.0)
                assert inside.images == {}
            else:
                sim.step(target, -1.0)
            frames = [sim.step(target, -1.0) for _ in range(2)]
            runs.append(frames)
    for plain, off in zip(*runs, strict=True):
        np.testing.assert_array_equal(plain.eef_pos, off.eef_pos)
        np.testing.assert_array_equal(plain.images["front"], off.images["front"])


def test_pooled_simulator_replays_bit_for_bit_like_a_new_one():
    """The eval's SimPool resets one simulator per target instead of building one per replay: after another
    path (and with cameras, rendered frames too), a replay on the reset simulator equals a new simulator's,
    also after another arm's simulator was built and rendered in between (each renders into its own GL
    context, not the last-built one)."""
    line = np.linspace([-0.15, -0.1, 1.0], [0.0, 0.1, 1.1], 12)
    other = np.linspace([0.0, 0.15, 0.95], [-0.2, -0.15, 1.15], 12)
    robot = "UR5e"
    fresh = replay_trajectory(robot, line, cameras=["front"], image_size=32)
    with SimPool() as pool:
        replay_trajectory(robot, other, cameras=["front"], image_size=32, pool=pool)
        replay_trajectory("Jaco", other, cameras=["front"], image_size=32, pool=pool)
        pooled = replay_trajectory(robot, line, cameras=["front"], image_size=32, pool=pool)
        assert len(pool) == 2  # the third replay reused the first one's simulator
    assert np.array_equal(pooled.achieved, fresh.achieved)
    assert np.array_equal(pooled.images["front"], fresh.images["front"])


def test_a_camera_pool_replays_unrendered_on_its_rendered_simulator_with_the_same_numbers():
    """The eval's pool has the imitation's cameras: its unrendered replays (floors, baselines) run on the same
    simulator with the cameras off, and give a camera-less simulator's path bit for bit; a rendered replay
    after them still equals a new simulator's, images included."""
    line = np.linspace([-0.15, -0.1, 1.0], [0.0, 0.1, 1.1], 12)
    other = np.linspace([0.0, 0.15, 0.95], [-0.2, -0.15, 1.15], 12)
    robot = "Sawyer"
    unrendered = replay_trajectory(robot, other, cameras=[], image_size=64)
    rendered = replay_trajectory(robot, line, cameras=["front"], image_size=32)
    with SimPool(["front"], 32) as pool:
        pooled_unrendered = replay_trajectory(robot, other, cameras=[], image_size=64, pool=pool)
        pooled_rendered = replay_trajectory(robot, line, cameras=["front"], image_size=32, pool=pool)
        assert len(pool) == 1 and pooled_unrendered.images == {}
    assert np.array_equal(pooled_unrendered.achieved, unrendered.achieved)
    assert np.array_equal(pooled_rendered.achieved, rendered.achieved)
    assert np.array_equal(pooled_rendered.images["front"], rendered.images["front"])


def test_without_reflections_the_arm_moves_the_same_and_a_few_pixels_change():
    """The eval renders robot B without MuJoCo's planar reflections (SimPool(reflections=False), ArmSim's: a
    second, mirrored drawing of the scene): the same physics bit for bit, a picture differing on a few
    percent of the pixels."""
    line = np.linspace([-0.15, -0.1, 1.0], [0.0, 0.1, 1.1], 6)
    reflected = replay_trajectory("Panda", line, cameras=["front"], image_size=32)
    with SimPool(["front"], 32, reflections=False) as pool:
        plain = replay_trajectory("Panda", line, cameras=["front"], image_size=32, pool=pool)
    assert np.array_equal(plain.achieved, reflected.achieved)
    changed = (plain.images["front"] != reflected.images["front"]).any(axis=-1).mean()
    assert 0 < changed < 0.05, changed


def test_sawyer_turns_its_base_joint():
    """Sawyer's joint 0 turns when the target is sideways: its link 0 rested on its base's collision mesh,
    and the friction of that contact held the joint still under full torque (rtcn.sim.env's
    exclude_base_contacts). Commanded 20 cm to the side, it gets there on joint 0, not by folding the others."""
    with ArmSim("Sawyer", [], 32) as sim:
        home = sim.frame()
        q0 = sim.sim.data.qpos[sim._arm_qpos_idx[0]]
        for _ in range(40):
            frame = sim.step(home.eef_pos + np.array([0.0, -0.2, 0.0]), -1.0)
        turned = abs(sim.sim.data.qpos[sim._arm_qpos_idx[0]] - q0)
    assert turned > 0.1, f"Sawyer's joint 0 turned {turned:.4f} rad"
    assert np.linalg.norm(frame.eef_pos - home.eef_pos - [0.0, -0.2, 0.0]) < 0.01


def test_close_frees_the_renderer_and_its_gl_context_at_once():
    """ArmSim.close keeps the objects alive before it out of robosuite's full collection (ArmSim.close says
    why); the closed simulator's renderer and its MuJoCo GL context must still be gone when close returns."""
    frozen = gc.get_freeze_count()
    sim = ArmSim("Panda", ["front"], 32, 20)
    renderer = sim.env.sim._render_context_offscreen
    refs = [weakref.ref(renderer), weakref.ref(renderer.con)]
    del renderer
    sim.close()
    assert [ref() is None for ref in refs] == [True, True]
    assert gc.get_freeze_count() <= frozen  # nothing left frozen
