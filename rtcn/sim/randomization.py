"""Domain randomization applied between control steps: colours, lighting, small camera-pose jitter, textures.

Colours are drawn once per frame for the whole scene (`colours`), or once per camera (`colours-per-camera`):
then each camera sees its own draw, so two views of one instant share the pose but not the colours, and a
multi-view loss cannot match them by colour alone.

robosuite 1.5.1's TextureModder (behind `DomainRandomizationWrapper(randomize_color=True)`) refuses to run
unless mujoco is exactly 3.1.1, and the project pins mujoco >=3.2.3,<3.3, so colours are drawn straight into the
model's `geom_rgba` and `mat_rgba`; the next render shows them. Lighting and camera use robosuite's modders,
which perturb around the nominal values saved at construction.

`textures` gives every surface of the scene (table, floor, walls) one of the procedural textures each scene
carries (rtcn.sim.env.TEXTURE_BUILTINS) at a random scale, and every material, the arm's included, random
specular, shininess and emission. robosuite's arm meshes have no texture coordinates, so a texture on them
would render as its mean colour: the arm gets the material draws, not the patterns.
"""

import mujoco
import numpy as np
from robosuite.utils.mjmod import CameraModder, LightingModder

from rtcn.sim.env import TEXTURE_BUILTINS, robot_geom_mask
from rtcn.sim.settings import DEFAULT_PARTS, check_parts

MATERIAL_RANGES = {"mat_specular": (0.0, 1.0), "mat_shininess": (0.0, 1.0), "mat_emission": (0.0, 0.3)}


class DomainRandomizer:
    """Randomizes one sim in place, reproducibly from `seed`; `parts` picks which of `PARTS` it perturbs
    (the learning study measures what each one costs)."""

    def __init__(self, sim, cameras: list[str], seed: int, parts: tuple[str, ...] | list[str] = DEFAULT_PARTS):
        self.sim = sim
        self.parts = frozenset(check_parts(list(parts)))
        self.per_camera = "colours-per-camera" in self.parts  # then `show(camera)` before each render
        self.rng = np.random.RandomState(seed)
        self.cameras = list(cameras)
        self._view_colours: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        model = sim.model._model
        self._geom_rgba = model.geom_rgba.copy()
        self._mat_rgba = model.mat_rgba.copy()
        self._geom_matid = model.geom_matid.copy()
        self._materials = {name: getattr(model, name).copy() for name in (*MATERIAL_RANGES, "mat_texrepeat")}
        self._textured = np.array(
            [
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MATERIAL, f"rtcn_mat{i}")
                for i in range(len(TEXTURE_BUILTINS))
            ]
        )
        self._surfaces = np.flatnonzero(~robot_geom_mask(model) & (model.geom_rgba[:, 3] > 0))
        self.lighting = LightingModder(sim, random_state=self.rng, randomize_active=False)
        self.camera = CameraModder(
            sim,
            random_state=self.rng,
            camera_names=cameras,
            position_perturbation_size=0.02,
            rotation_perturbation_size=0.05,
            fovy_perturbation_size=3.0,
        )

    def _draw_colours(self) -> tuple[np.ndarray, np.ndarray]:
        model = self.sim.model._model
        # The scene's own materials only, not the texture part's (the last ones): the draws, and so a seed's
        # colours, stay what they were before that part existed.
        n_own = model.nmat - len(self._textured)
        return self.rng.uniform(0.05, 1.0, size=(model.ngeom, 3)), self.rng.uniform(0.05, 1.0, size=(n_own, 3))

    def _paint(self, colours: tuple[np.ndarray, np.ndarray]) -> None:
        model = self.sim.model._model
        # Keep alpha: invisible and transparent geoms stay so.
        model.geom_rgba[:, :3], model.mat_rgba[: len(colours[1]), :3] = colours

    def randomize(self) -> None:
        if "colours" in self.parts:
            self._paint(self._draw_colours())
        if self.per_camera:  # drawn now, in camera order; painted by `show` as each camera renders
            self._view_colours = {cam: self._draw_colours() for cam in self.cameras}
        if "lighting" in self.parts:
            self.lighting.randomize()
        if "camera" in self.parts:
            self.camera.randomize()
        if "textures" in self.parts:
            self._texture()

    def _texture(self) -> None:
        model = self.sim.model._model
        model.geom_matid[self._surfaces] = self.rng.choice(self._textured, size=len(self._surfaces))
        model.mat_texrepeat[self._textured] = self.rng.uniform(1.0, 8.0, size=(len(self._textured), 2))
        model.mat_rgba[self._textured, :3] = self.rng.uniform(0.05, 1.0, size=(len(self._textured), 3))
        for name, (low, high) in MATERIAL_RANGES.items():
            getattr(model, name)[:] = self.rng.uniform(low, high, size=model.nmat)

    def show(self, camera: str) -> None:
        """Paint `camera`'s own colour draw into the scene; call it right before that camera renders."""
        if camera in self._view_colours:
            self._paint(self._view_colours[camera])

    def restore(self) -> None:
        model = self.sim.model._model
        model.geom_rgba[:] = self._geom_rgba
        model.mat_rgba[:] = self._mat_rgba
        model.geom_matid[:] = self._geom_matid
        for name, values in self._materials.items():
            getattr(model, name)[:] = values
        self.lighting.restore_defaults()
        self.camera.restore_defaults()
