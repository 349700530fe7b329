"""Procedural embodiments: a robosuite arm with every link rescaled, so that each episode shows an arm no other
episode has (`rtcn collect --embodiment scaled`) and a reader cannot learn the look of five particular arms.

Link i's scale s_i stretches its own meshes, geoms, sites and joints (uniformly: length and thickness together)
and the offset of its child link; the gripper keeps its size, the controller (OSC on MuJoCo's Jacobians) and the
labels (the grip site, the cameras) work unchanged. Masses are kept: the controller compensates.
"""

import numpy as np

# Each link's scale is drawn uniformly from this range: arms from three quarters to 1.3 times their own size.
LINK_SCALE_RANGE = (0.75, 1.3)
MAX_LINKS = 32  # scales drawn per episode; an arm uses as many as it has bodies (robosuite's arms: 9-20)
ARM_PREFIX = "robot0_"  # robosuite's name prefix of the arm's own bodies (the gripper's is gripper0_)


def draw_link_scales(rng: np.random.Generator) -> list[float]:
    """MAX_LINKS link scales for one episode; `scale_links` uses the first ones."""
    return [round(float(s), 4) for s in rng.uniform(*LINK_SCALE_RANGE, size=MAX_LINKS)]


def _scaled(text: str | None, factor: float, default: str = "0 0 0") -> str:
    return " ".join(f"{float(x) * factor:.6g}" for x in (text or default).split())


def scale_links(robot_model, scales: list[float]) -> list[float]:
    """Rescale the arm's bodies (prefix ARM_PREFIX, in tree order) in place, body i by scales[i]; return the
    scales used, one per arm body."""
    meshes = {mesh.get("name"): mesh for mesh in robot_model.asset.findall("mesh")}
    used: list[float] = []
    scaled_meshes: set[str] = set()

    def walk(body, parent_scale: float) -> None:
        own = parent_scale
        if (body.get("name") or "").startswith(ARM_PREFIX):
            if len(used) == len(scales):
                raise ValueError(f"the arm has more than {len(scales)} bodies to scale")
            own = scales[len(used)]
            used.append(own)
            body.set("pos", _scaled(body.get("pos"), parent_scale))
            for child in [
                *body.findall("geom"),
                *body.findall("site"),
                *body.findall("joint"),
                *body.findall("inertial"),
            ]:
                if child.get("pos") is not None:
                    child.set("pos", _scaled(child.get("pos"), own))
                if child.tag == "geom" and child.get("size") is not None and child.get("mesh") is None:
                    child.set("size", _scaled(child.get("size"), own))
                mesh = meshes.get(child.get("mesh")) if child.tag == "geom" else None
                if mesh is not None and mesh.get("name") not in scaled_meshes:
                    mesh.set("scale", _scaled(mesh.get("scale"), own, default="1 1 1"))
                    scaled_meshes.add(mesh.get("name"))
        for child in body.findall("body"):
            walk(child, own)

    for body in robot_model.worldbody.findall("body"):
        walk(body, 1.0)
    return used
