"""Generated arms built: an rtcn.sim.arm_design.ArmDesign as a robosuite robot model (`Generated`, a
FixedBaseRobot on robosuite's NullMount), so robosuite's OSC drives it and its gripper (any of
rtcn.robots.ALL_GRIPPERS) mounts and labels exactly as on robosuite's own arms. Its home pose is solved on the
built model (`solve_home`): the grip site at the workspace's centre, pointing down.
"""

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from tempfile import NamedTemporaryFile

import mujoco
import numpy as np
from robosuite.models.robots.manipulators.manipulator_model import ManipulatorModel
from robosuite.robots import register_robot_class

from rtcn.errors import RtcnError
from rtcn.robots import WORKSPACE
from rtcn.sim.arm_design import ArmDesign

DENSITY_KG_M3 = 700.0  # links are hollow shells in real arms: lighter than solid aluminium
# Torque limits by chain position (N m): shoulder joints carry the arm, the wrist only the gripper.
TORQUE_LIMITS = (150.0, 150.0, 120.0, 80.0, 40.0, 30.0, 30.0)
JOINT_RANGE = 3.0  # rad either way, every joint
# The links draw no contacts (visual geoms only): a generated arm cannot jam on itself or on the table; its
# gripper and pedestal collide as robosuite's do.
_AXES = {"yaw": "0 0 1", "pitch": "0 1 0", "roll": "0 0 1"}


def _geom(shape: str, radius: float, length: float, rgba, centre_z: float, name: str) -> str:
    """A link's visual geom along its body's z from 0 to `length` (a capsule's caps round the joints)."""
    half = max(length / 2, 1e-3)
    size = {"capsule": f"{radius} {half}", "cylinder": f"{radius} {half}", "box": f"{radius} {radius} {half}"}[shape]
    colour = " ".join(str(c) for c in rgba)
    return (
        f'<geom name="{name}" type="{shape}" size="{size}" pos="0 0 {centre_z}" rgba="{colour}" '
        'contype="0" conaffinity="0" group="1"/>'
    )


def _inertial(radius: float, length: float) -> str:
    """A solid cylinder's mass and inertia at DENSITY_KG_M3, centred on the link."""
    length = max(length, 0.02)
    mass = DENSITY_KG_M3 * np.pi * radius**2 * length
    ixx = mass * (3 * radius**2 + length**2) / 12
    izz = mass * radius**2 / 2
    return f'<inertial pos="0 0 {length / 2:.5f}" mass="{mass:.4f}" diaginertia="{ixx:.6f} {ixx:.6f} {izz:.6f}"/>'


def _link_body(design: ArmDesign, i: int) -> str:
    """Joint body i and everything after it; it sits at the end of body i - 1 (its length up, its side across)."""
    link = design.links[i]
    colour = " ".join(str(c) for c in link.rgba)
    pos = "0 0 0" if i == 0 else f"0 {design.links[i - 1].side} {design.links[i - 1].length}"
    turn = 'quat="0.7071 0.7071 0 0" ' if link.kind == "pitch" else ""  # a pitch joint's housing lies across
    housing = (
        f'<geom name="housing{i}" type="cylinder" size="{link.radius * 1.25:.4f} {link.radius * 0.8:.4f}" {turn}'
        f'rgba="{colour}" contype="0" conaffinity="0" group="1"/>'
    )
    after = (
        _link_body(design, i + 1)
        if i + 1 < design.joints
        else f'<body name="right_hand" pos="0 0 {link.length}"></body>'
    )
    return (
        f'<body name="link{i + 1}" pos="{pos}">{_inertial(link.radius, link.length)}'
        f'<joint name="joint{i + 1}" axis="{_AXES[link.kind]}" limited="true" range="-{JOINT_RANGE} {JOINT_RANGE}" '
        'damping="0.5" armature="0.05" frictionloss="0.01"/>'
        f"{housing}{_geom(link.shape, link.radius, link.length, link.rgba, link.length / 2, f'link{i + 1}_vis')}"
        f"{after}</body>"
    )


def arm_xml(design: ArmDesign) -> str:
    """The design as a robosuite robot MJCF: body `base` on the pedestal, one body per joint, `right_hand` at the
    flange (where robosuite mounts the gripper, its +z out of the flange). Zero pose: the arm straight up."""
    actuators = "".join(
        f'<motor name="torq_j{i + 1}" joint="joint{i + 1}" ctrllimited="true" '
        f'ctrlrange="-{TORQUE_LIMITS[i]} {TORQUE_LIMITS[i]}"/>'
        for i in range(design.joints)
    )
    h, r = design.pedestal_height, design.pedestal_radius
    size = f"{r} {h / 2}" if design.pedestal_shape == "cylinder" else f"{r} {r} {h / 2}"
    colour = " ".join(str(c) for c in design.pedestal_rgba)
    pedestal = (
        f'<geom name="pedestal" type="{design.pedestal_shape}" size="{size}" pos="0 0 {-h / 2}" rgba="{colour}"/>'
    )
    return (
        f'<mujoco model="generated"><compiler angle="radian"/><actuator>{actuators}</actuator><asset/>'
        '<worldbody><body name="base" pos="0 0 0"><inertial diaginertia="0 0 0" mass="0" pos="0 0 0"/>'
        f'<site name="right_center" pos="0 0 0" size="0.01" rgba="1 0.3 0.3 1" group="2"/>{pedestal}'
        f"{_link_body(design, 0)}</body></worldbody></mujoco>"
    )


_BUILDING: list[ArmDesign] = []  # the design `Generated` builds next (set by `building`)


@contextmanager
def building(design: ArmDesign) -> Iterator[None]:
    """Inside, robosuite's `Generated` robot model is this design (robosuite builds models by class name, with
    no arguments of ours)."""
    _BUILDING.append(design)
    try:
        yield
    finally:
        _BUILDING.pop()


@register_robot_class("FixedBaseRobot")
class Generated(ManipulatorModel):  # robosuite finds robot models by class name: rtcn.robots.GENERATED
    """robosuite's robot model of the design being built (`building`)."""

    arms = ["right"]

    def __init__(self, idn=0):
        if not _BUILDING:
            raise RtcnError("a generated arm is built from its design: rtcn.sim.generated_arm.building(design)")
        self.design = _BUILDING[-1]
        with NamedTemporaryFile("w", suffix=".xml", delete=False) as f:
            f.write(arm_xml(self.design))
        try:
            super().__init__(f.name, idn=idn)
        finally:
            Path(f.name).unlink()

    @property
    def default_base(self):
        return "NullMount"

    @property
    def default_gripper(self):
        return {"right": self.design.gripper}

    @property
    def default_controller_config(self):
        return {"right": "default_panda"}

    @property
    def init_qpos(self):
        return home_guess(self.design)

    @property
    def base_xpos_offset(self):
        # robosuite's table placement of its own arms (x = -0.56 for the 0.8 m table), the base on the pedestal.
        return {"table": lambda table_length: (-0.16 - table_length / 2, 0, self.design.pedestal_height)}

    @property
    def top_offset(self):
        return np.array((0, 0, 1.0))

    @property
    def _horizontal_radius(self):
        return 0.5

    @property
    def arm_type(self):
        return "single"


def home_guess(design: ArmDesign) -> np.ndarray:
    """A start for `solve_home`: the shoulder leaning forward, the elbow bent, the wrist pointing down."""
    q = np.zeros(design.joints)
    pitches = [i for i, link in enumerate(design.links) if link.kind == "pitch"]
    q[pitches[0]], q[pitches[1]], q[pitches[2]] = 0.5, 1.6, 1.0
    return q


def solve_home(
    model: mujoco.MjModel, data: mujoco.MjData, qpos_idx: np.ndarray, dof_idx: np.ndarray, site: int
) -> np.ndarray:
    """Arm joint positions that put `site` at the workspace's centre pointing straight down (its z axis along
    world -z), by damped least squares from the current pose; the rotation about the vertical stays free, so a
    5-joint arm has a solution too."""
    target = (np.asarray(WORKSPACE.low) + np.asarray(WORKSPACE.high)) / 2
    down = np.array([0.0, 0.0, -1.0])
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(300):
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        z_axis = data.site_xmat[site].reshape(3, 3)[:, 2]
        err = np.concatenate([target - data.site_xpos[site], np.cross(z_axis, down)])
        if np.linalg.norm(err) < 1e-5:
            break
        mujoco.mj_jacSite(model, data, jacp, jacr, site)
        jac = np.vstack([jacp[:, dof_idx], jacr[:, dof_idx]])
        step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(6), err)
        data.qpos[qpos_idx] = np.clip(data.qpos[qpos_idx] + step, -JOINT_RANGE, JOINT_RANGE)
    return data.qpos[qpos_idx].copy()
