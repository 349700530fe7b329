"""Simplified visual meshes (rtcn.sim.meshes): the same physics bit for bit, nearly the same picture, fewer
triangles drawn; the geoms that collide keep robosuite's meshes."""

import mujoco
import numpy as np
import pytest

from rtcn.sim.env import ArmSim
from rtcn.sim.meshes import KEEP_FRACTION, SUFFIX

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
