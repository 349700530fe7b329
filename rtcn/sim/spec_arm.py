"""robosuite's side of an arm spec (rtcn.arm_spec): the robot model robosuite builds under the spec's name.

A spec naming one of robosuite's robots needs nothing more than that robot, checked to be a fixed-base single
arm. A spec naming an MJCF file becomes a robosuite ManipulatorModel subclass of that name (robosuite
registers robot models by class name), mounted on robosuite's RethinkMount like the six arms.
"""

import numpy as np
from robosuite.models.robots.manipulators.manipulator_model import ManipulatorModel
from robosuite.robots import ROBOT_CLASS_MAPPING, FixedBaseRobot

from rtcn.arm_spec import ArmSpec, mjcf_path
from rtcn.errors import RtcnError

# The spec each MJCF model class of this process was made from: another spec under the name replaces it.
_BUILT: dict[str, ArmSpec] = {}


def _fixed_arms() -> list[str]:
    return sorted(name for name, cls in ROBOT_CLASS_MAPPING.items() if cls is FixedBaseRobot)


def ensure_model(spec: ArmSpec) -> None:
    """Make robosuite able to build `spec.name`, or raise one RtcnError saying why it cannot."""
    if spec.robot is not None:
        if ROBOT_CLASS_MAPPING.get(spec.robot) is not FixedBaseRobot:
            raise RtcnError(
                f"arm spec {spec.name!r}: robot {spec.robot!r} is not a fixed-base arm robosuite has registered; "
                f"those are {', '.join(_fixed_arms())}"
            )
        return
    if _BUILT.get(spec.name) == spec:
        return  # its model class exists in this process already
    path = mjcf_path(spec.mjcf)
    if not path.is_file():
        raise RtcnError(
            f"arm {spec.name!r} is built from {path}, which is not a file here; put the arm's MJCF file back "
            "there, or use the arm only as robot A (training and watching it need no MJCF)"
        )
    # No home of its own: robosuite starts it at zero and rtcn.sim.env solves the home from there.
    home = np.zeros(spec.joints) if spec.home_qpos is None else np.array(spec.home_qpos)

    def __init__(self, idn=0):  # noqa: N807 (robosuite builds the model by calling its class with an id)
        ManipulatorModel.__init__(self, str(path), idn=idn)

    attributes = {
        "__init__": __init__,
        "__doc__": f"{spec.name}: an arm from {spec.mjcf} (rtcn arm spec).",
        "arms": ["right"],
        "default_base": property(lambda self: "RethinkMount"),
        "default_gripper": property(lambda self: {"right": spec.gripper}),
        "default_controller_config": property(lambda self: {"right": "default_panda"}),
        "init_qpos": property(lambda self: home),
        "base_xpos_offset": property(lambda self: {"table": lambda length: (-0.16 - length / 2, 0, 0)}),
        "top_offset": property(lambda self: np.array((0, 0, 1.0))),
        "_horizontal_radius": property(lambda self: 0.5),
        "arm_type": property(lambda self: "single"),
    }
    type(spec.name, (ManipulatorModel,), attributes)  # robosuite's RobotModelMeta registers it by its name
    ROBOT_CLASS_MAPPING[spec.name] = FixedBaseRobot
    _BUILT[spec.name] = spec
