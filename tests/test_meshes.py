"""Simplified visual meshes (rtcn.sim.meshes): the same physics bit for bit, nearly the same picture, fewer
triangles drawn; the geoms that collide keep robosuite's meshes."""

import mujoco
import numpy as np
import pytest

from rtcn.sim.env import ArmSim
from rtcn.sim.meshes import CACHE_ENV, KEEP_FRACTION, SUFFIX, cache_dir, is_whole_stl

STEPS = 8


def run(robot: str, detail: str) -> tuple[np.ndarray, np.ndarray, mujoco.MjModel]:
    """(eef positions and states of a short reach, the front images, the compiled model)."""
    with ArmSim(robot, ["front"], 48, mesh_detail=detail) as sim:
        home = sim.reset().eef_pos
        frames = [sim.step(home + np.array([0.04, -0.03, -0.05]) * (k + 1) / STEPS, 0.5) for k in range(STEPS)]
        model = sim.sim.model._model
        return (
            np.array([np.concatenate([f.eef_pos, f.state]) for f in frames]),
            np.array([f.images["front"] for f in frames]),
            model,
        )


@pytest.mark.parametrize("robot", ["Panda", "Jaco"])  # Jaco: meshes shared by visual and collision geoms
def test_simplified_meshes_change_the_picture_not_the_physics(robot):
    full_path, full_images, full = run(robot, "full")
    path, images, simple = run(robot, "simplified")
    np.testing.assert_array_equal(path, full_path)  # bit for bit
    changed = np.abs(images.astype(int) - full_images.astype(int)).max(axis=-1) > 32
    assert 0 < changed.mean() < 0.05, f"{changed.mean():.1%} of the pixels changed by more than 32 levels"

    def drawn_faces(model: mujoco.MjModel) -> int:
        visual = (model.geom_type == mujoco.mjtGeom.mjGEOM_MESH) & (model.geom_contype == 0)
        visual &= model.geom_conaffinity == 0
        return int(model.mesh_facenum[model.geom_dataid[visual]].sum())

    assert drawn_faces(simple) < (KEEP_FRACTION + 0.1) * drawn_faces(full)

    def collision_meshes(model: mujoco.MjModel) -> list[tuple[str, int]]:
        solid = (model.geom_type == mujoco.mjtGeom.mjGEOM_MESH) & (model.geom_contype + model.geom_conaffinity > 0)
        ids = model.geom_dataid[solid]
        return [(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_MESH, i), int(model.mesh_facenum[i])) for i in ids]

    assert collision_meshes(simple) == collision_meshes(full)
    assert not any(name.endswith(SUFFIX) for name, _ in collision_meshes(simple))


@pytest.mark.parametrize("damage", ["missing", "truncated", "garbage"])
def test_a_damaged_cached_mesh_is_made_again(tmp_path, monkeypatch, damage):
    """The cache is rebuilt, not trusted: a missing, truncated or garbage copy is reduced again and the scene
    builds as with a fresh cache."""
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    with ArmSim("Jaco", [], 32, render=False):
        pass
    copies = sorted(cache_dir().glob("*.stl"))
    assert copies and all(is_whole_stl(p) for p in copies)
    first, whole = copies[0], copies[0].read_bytes()
    if damage == "missing":
        first.unlink()
    elif damage == "truncated":
        first.write_bytes(whole[: len(whole) // 2])
    else:
        first.write_bytes(b"\x00garbage" * 100)
    assert not is_whole_stl(first)
    with ArmSim("Jaco", [], 32, render=False):
        pass
    assert first.read_bytes() == whole
