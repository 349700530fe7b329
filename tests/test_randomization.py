"""Domain randomization parts: each part perturbs its own part of the scene and nothing else."""

from dataclasses import replace

import numpy as np
import pytest

from rtcn.collect.plan import EpisodeJob
from rtcn.collect.recorder import record_episode
from rtcn.configs.collect import CollectConfig
from rtcn.data.features import image_key
from rtcn.errors import RtcnError
from rtcn.sim.env import TEXTURE_BUILTINS, ArmSim, robot_geom_mask
from rtcn.sim.randomization import DEFAULT_PARTS, MATERIAL_RANGES, DomainRandomizer

STATE_PARTS = (*DEFAULT_PARTS, "textures")


def _scene_state(sim) -> dict[str, np.ndarray]:
    model = sim.model._model
    cam = model.camera(sim.model.camera_name2id("front"))
    own = model.nmat - len(TEXTURE_BUILTINS)  # the texture part's materials come last
    return {
        "colours": np.concatenate([model.geom_rgba.ravel(), model.mat_rgba[:own].ravel()]).copy(),
        "lighting": np.concatenate([model.light_pos.ravel(), model.light_diffuse.ravel()]).copy(),
        "camera": np.concatenate([cam.pos, cam.quat, cam.fovy]).copy(),
        "textures": np.concatenate(
            [
                model.geom_matid,
                model.mat_texrepeat.ravel(),
                model.mat_rgba[own:].ravel(),
                *(getattr(model, name) for name in MATERIAL_RANGES),
            ]
        ).copy(),
    }


@pytest.fixture(scope="module")
def arm():
    """One sim for the module: every test restores what it randomized (checked below)."""
    with ArmSim("Panda", ["front"], 32, render=False) as sim:
        yield sim


@pytest.mark.parametrize(
    "parts",
    [["colours"], ["lighting"], ["camera"], ["textures"], ["colours", "lighting"], [*DEFAULT_PARTS, "textures"]],
)
def test_each_part_changes_only_its_own_state(arm, parts):
    before = _scene_state(arm.sim)
    randomizer = DomainRandomizer(arm.sim, ["front"], seed=3, parts=parts)
    randomizer.randomize()
    after = _scene_state(arm.sim)
    changed = {name for name in STATE_PARTS if not np.array_equal(before[name], after[name])}
    assert changed == set(parts)
    randomizer.restore()
    restored = _scene_state(arm.sim)
    for name in STATE_PARTS:
        np.testing.assert_allclose(restored[name], before[name])


def test_unknown_part_names_the_valid_ones(arm):
    with pytest.raises(RtcnError) as err:
        DomainRandomizer(arm.sim, ["front"], seed=0, parts=["colors"])
    assert "'colors'" in str(err.value) and "colours, lighting, camera, colours-per-camera, textures" in str(err.value)
    with pytest.raises(RtcnError, match="colours and colours-per-camera exclude each other"):
        DomainRandomizer(arm.sim, ["front"], seed=0, parts=["colours", "colours-per-camera"])


def test_colours_per_camera_gives_each_camera_its_own_draw_until_the_next(arm):
    before = _scene_state(arm.sim)["colours"]
    randomizer = DomainRandomizer(arm.sim, ["front", "side"], seed=3, parts=["colours-per-camera"])
    randomizer.randomize()
    assert np.array_equal(_scene_state(arm.sim)["colours"], before)  # painted only as a camera renders
    seen = {}
    for cam in ("front", "side", "front"):
        randomizer.show(cam)
        seen.setdefault(cam, []).append(_scene_state(arm.sim)["colours"])
    np.testing.assert_array_equal(seen["front"][0], seen["front"][1])
    assert not np.array_equal(seen["front"][0], seen["side"][0])
    randomizer.randomize()
    randomizer.show("front")
    assert not np.array_equal(_scene_state(arm.sim)["colours"], seen["front"][0])
    randomizer.restore()
    np.testing.assert_allclose(_scene_state(arm.sim)["colours"], before)


def test_before_render_runs_the_hook_before_each_camera_renders():
    """Rendered for real: a hook that paints the scene red for one camera and blue for the other."""
    with ArmSim("Panda", ["front", "side"], 32) as sim:
        sim.reset()
        model, calls = sim.sim.model._model, []
        original = model.geom_rgba.copy(), model.mat_rgba.copy()

        def paint(cam):
            calls.append(cam)
            colour = [1.0, 0.0, 0.0] if cam == "front" else [0.0, 0.0, 1.0]
            model.geom_rgba[:, :3], model.mat_rgba[:, :3] = colour, colour

        with sim.before_render(paint):
            frame = sim.step(sim.frame().eef_pos, -1.0)
        assert set(calls) == {"front", "side"}  # (robosuite renders twice in the first step after a reset)
        n_calls = len(calls)
        red, blue = (frame.images[cam].reshape(-1, 3).astype(float).mean(axis=0) for cam in ("front", "side"))
        assert red[0] > red[2] and blue[2] > blue[0]
        model.geom_rgba[:], model.mat_rgba[:] = original
        after = sim.step(sim.frame().eef_pos, -1.0)  # the hook is gone: one scene for both cameras again
        assert len(calls) == n_calls
        assert not np.allclose(after.images["front"], frame.images["front"])


def test_collector_paints_per_camera_colours_reproducibly(tmp_path):
    """`rtcn collect --randomize-parts colours-per-camera`'s episode loop: the hook is installed (colours
    show), the draws follow the seed, and the hook is gone after the episode."""
    config = CollectConfig(root=tmp_path, repo_id="local/x", robots=["Panda"], frames=2, image_size=32)
    with ArmSim("Panda", ["front", "side"], 32) as sim:

        def images(parts):
            rows, _ = record_episode(sim, EpisodeJob("Panda", 0), replace(config, randomize_parts=parts))
            return np.stack([row[image_key(cam)] for row in rows for cam in ("front", "side")])

        plain, per_camera = images([]), images(["colours-per-camera"])
        assert not np.array_equal(plain, per_camera)
        np.testing.assert_array_equal(images(["colours-per-camera"]), per_camera)
        np.testing.assert_array_equal(images([]), plain)


def test_textures_pattern_the_scene_and_leave_the_arm_its_materials():
    """Rendered for real: the table, floor and walls get the procedural textures, the arm's geoms keep their
    own materials (their meshes have no texture coordinates), and the images change."""
    with ArmSim("Panda", ["front"], 32) as sim:
        frame = sim.reset()
        model = sim.sim.model._model
        before, plain = model.geom_matid.copy(), sim.step(frame.eef_pos, -1.0).images["front"]
        randomizer = DomainRandomizer(sim.sim, ["front"], seed=1, parts=["textures"])
        randomizer.randomize()
        textured = sim.step(frame.eef_pos, -1.0).images["front"]
        robot = robot_geom_mask(model)
        np.testing.assert_array_equal(model.geom_matid[robot], before[robot])
        names = {model.material(i).name for i in model.geom_matid[~robot & (model.geom_rgba[:, 3] > 0)]}
        assert names and names <= {f"rtcn_mat{i}" for i in range(len(TEXTURE_BUILTINS))}
        assert np.abs(textured.astype(int) - plain).mean() > 5
        randomizer.restore()
        np.testing.assert_array_equal(model.geom_matid, before)
