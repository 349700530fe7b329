"""Domain randomization parts: each part perturbs its own part of the scene and nothing else."""

import numpy as np
import pytest

from rtcn.errors import RtcnError
from rtcn.sim.env import ArmSim
from rtcn.sim.randomization import PARTS, DomainRandomizer


def _scene_state(sim) -> dict[str, np.ndarray]:
    model = sim.model._model
    cam = model.camera(sim.model.camera_name2id("front"))
    return {
        "colours": np.concatenate([model.geom_rgba.ravel(), model.mat_rgba.ravel()]).copy(),
        "lighting": np.concatenate([model.light_pos.ravel(), model.light_diffuse.ravel()]).copy(),
        "camera": np.concatenate([cam.pos, cam.quat, cam.fovy]).copy(),
    }


@pytest.fixture(scope="module")
def arm():
    """One sim for the module: every test restores what it randomized (checked below)."""
    with ArmSim("Panda", ["front"], 32, render=False) as sim:
        yield sim


@pytest.mark.parametrize("parts", [["colours"], ["lighting"], ["camera"], ["colours", "lighting"], list(PARTS)])
def test_each_part_changes_only_its_own_state(arm, parts):
    before = _scene_state(arm.sim)
    randomizer = DomainRandomizer(arm.sim, ["front"], seed=3, parts=parts)
    randomizer.randomize()
    after = _scene_state(arm.sim)
    changed = {name for name in PARTS if not np.array_equal(before[name], after[name])}
    assert changed == set(parts)
    randomizer.restore()
    restored = _scene_state(arm.sim)
    for name in PARTS:
        np.testing.assert_allclose(restored[name], before[name])


def test_unknown_part_names_the_valid_ones(arm):
    with pytest.raises(RtcnError) as err:
        DomainRandomizer(arm.sim, ["front"], seed=0, parts=["colors"])
    assert "'colors'" in str(err.value) and "colours, lighting, camera" in str(err.value)
