"""A robosuite scene for rtcn: one arm at a table, no objects, driven by absolute world-frame OSC.

The seed paper recorded robosuite's default *delta* commands and could not learn from them; here every
command is an absolute world-frame end-effector position, the gripper held pointing down.
"""

import gc
import os
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext
from dataclasses import dataclass

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import robosuite  # noqa: E402
import robosuite.macros  # noqa: E402
import robosuite_models  # noqa: E402, F401  (registers its arms and grippers, Arx5 and VX300S among them, with robosuite)
from robosuite.controllers import load_composite_controller_config  # noqa: E402
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv  # noqa: E402
from robosuite.models.arenas import TableArena  # noqa: E402
from robosuite.models.tasks import ManipulationTask  # noqa: E402
from robosuite.utils.observables import sensor  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from rtcn.data.features import N_ARM_JOINTS  # noqa: E402
from rtcn.errors import RtcnError, check_choice, check_positive  # noqa: E402
from rtcn.geometry import mujoco_camera  # noqa: E402
from rtcn.robots import (  # noqa: E402
    ALL_GRIPPERS,
    ARM_JOINTS,
    BASE_OFFSETS,
    GENERATED,
    GRIP_SITE_POS,
    GRIPPER_HOME_QPOS,
    HOME_QPOS,
    JOINT_DYNAMICS,
    OWN_GRIPPERS,
    ROBOTS,
    SPEC_ARMS,
)
from rtcn.sim.arm_design import ArmDesign  # noqa: E402
from rtcn.sim.cameras import CAMERAS, RIG_CAMERAS, CameraSpec, camera_pose, spec_pose  # noqa: E402
from rtcn.sim.embodiment import scale_links  # noqa: E402
from rtcn.sim.generated_arm import building, solve_home  # noqa: E402
from rtcn.sim.meshes import simplify_visual_meshes  # noqa: E402
from rtcn.sim.settings import DEFAULT_KP, MESH_DETAILS, ROBOT_APPEARANCES  # noqa: E402
from rtcn.sim.spec_arm import ensure_model  # noqa: E402

# Images upright (OpenCV convention) instead of OpenGL's bottom-up rows.
robosuite.macros.IMAGE_CONVENTION = "opencv"

TABLE_FULL_SIZE = (0.8, 0.8, 0.05)
TABLE_OFFSET = (0.0, 0.0, 0.8)
SILHOUETTE_RGB = (255, 255, 255)
ROBOT_BODY_PREFIXES = ("robot0_", "gripper0_", "fixed_mount0_")  # robosuite's names for the arm's parts
# Procedural textures for the `textures` randomization part, built into every scene (unused otherwise).
TEXTURE_BUILTINS = ("checker", "gradient", "flat")


class RtcnTable(ManipulationEnv):
    """Single arm at a bare table, with rtcn's cameras and fast render settings baked into the MJCF."""

    def __init__(self, robots, link_scales: list[float] | None = None, mesh_detail: str = "simplified", **kwargs):
        self.link_scales = link_scales  # rtcn.sim.embodiment: every arm link rescaled; None: the arm as it is
        self.mesh_detail = mesh_detail  # rtcn.sim.meshes: "simplified" draws the arm from a fifth of its triangles
        self.link_scales_used: list[float] = []  # one per arm body, once the model is built
        self.table_full_size = TABLE_FULL_SIZE
        self.table_offset = np.array(TABLE_OFFSET)
        super().__init__(robots=robots, **kwargs)

    def reward(self, action=None) -> float:
        return 0.0

    def _load_model(self) -> None:
        super()._load_model()
        robot_model = self.robots[0].robot_model
        robot_model.set_base_xpos(table_base_xpos(self.robots[0].name, robot_model, self.table_full_size[0]))
        if self.link_scales is not None:
            self.link_scales_used = scale_links(robot_model, self.link_scales)
        exclude_base_contacts(robot_model)
        arena = TableArena(table_full_size=self.table_full_size, table_offset=self.table_offset)
        arena.set_origin([0, 0, 0])
        for name in [*CAMERAS, *(cam for cam in self.camera_names if cam in RIG_CAMERAS)]:
            pos, quat_wxyz = camera_pose(name)
            arena.set_camera(
                name, pos, quat_wxyz, camera_attribs={"fovy": str(CAMERAS.get(name, CAMERAS["front"]).fovy)}
            )
        self.model = ManipulationTask(mujoco_arena=arena, mujoco_robots=[robot_model])
        if self.mesh_detail == "simplified":
            simplify_visual_meshes(self.model.root)
        # Rendering dominates collection (software EGL, llvmpipe): no multisampling and no shadow maps. Measured
        # once on robosuite's Panda Lift scene, one 128 px camera: about 14 frames/s with the defaults, 36 without.
        visual = self.model.root.find("visual")
        if visual is None:
            visual = self.model.root.makeelement("visual", {})
            self.model.root.append(visual)
        quality = visual.find("quality")
        if quality is None:
            quality = visual.makeelement("quality", {})
            visual.append(quality)
        quality.set("offsamples", "0")
        quality.set("shadowsize", "0")
        asset = self.model.root.find("asset")
        for i, builtin in enumerate(TEXTURE_BUILTINS):
            tex = {"name": f"rtcn_tex{i}", "type": "2d", "builtin": builtin, "width": "64", "height": "64"}
            tex |= {"rgb1": "1 1 1", "rgb2": "0.15 0.15 0.15", "mark": "random", "random": "0.05", "markrgb": "0 0 0"}
            asset.append(asset.makeelement("texture", tex))
            asset.append(asset.makeelement("material", {"name": f"rtcn_mat{i}", "texture": f"rtcn_tex{i}"}))

    def _check_success(self) -> bool:
        return False

    def _load_robots(self) -> None:
        """robosuite's robots, then rtcn.robots' fixes to the models, where they have an entry: the arm's joints'
        JOINT_DYNAMICS and the gripper's grip site moved to GRIP_SITE_POS."""
        super()._load_robots()
        robot = self.robots[0]
        for joint in robot.robot_model.worldbody.iter("joint"):
            if joint.get("name", "").startswith(robot.robot_model.naming_prefix):
                for attribute, value in JOINT_DYNAMICS.get(robot.name, {}).items():
                    joint.set(attribute, str(value))
        gripper = robot.gripper["right"]
        if type(gripper).__name__ in GRIP_SITE_POS:
            site = gripper.worldbody.find(f".//site[@name='{gripper.important_sites['grip_site']}']")
            site.set("pos", " ".join(str(x) for x in GRIP_SITE_POS[type(gripper).__name__]))

    def _reset_internal(self) -> None:
        """robosuite's reset, the gripper then put at its rtcn.robots.GRIPPER_HOME_QPOS where it has one."""
        super()._reset_internal()
        gripper = self.robots[0].gripper["right"]
        if type(gripper).__name__ in GRIPPER_HOME_QPOS:
            self.sim.data.qpos[self.robots[0]._ref_gripper_joint_pos_indexes["right"]] = GRIPPER_HOME_QPOS[
                type(gripper).__name__
            ]


def table_base_xpos(robot: str, robot_model, table_length: float) -> np.ndarray:
    """Where `robot` stands: robosuite's table placement of its model, shifted by rtcn.robots.BASE_OFFSETS
    (robosuite-models' arms stand too far back to reach rtcn's workspace box)."""
    return np.add(robot_model.base_xpos_offset["table"](table_length), BASE_OFFSETS.get(robot, (0.0, 0.0, 0.0)))


def exclude_base_contacts(robot_model) -> None:
    """Exclude contacts between the arm's static bodies (base, mount) and its first moving link. MuJoCo filters
    parent-child contacts only between moving bodies, and robosuite's Sawyer link 0 rests on its base's
    collision mesh: the friction of that contact held joint 0 still under full torque, so Sawyer reached
    sideways with its other joints and lagged centimetres behind on some paths (robosuite fixed the same for
    Jaco in ARISE-Initiative/robosuite#235). Arms without such a contact behave exactly as before."""
    pairs: list[tuple[str, str]] = []

    def walk(body, static: list[str]) -> None:
        if body.find("joint") is not None:
            pairs.extend((s, body.get("name")) for s in static)
            return
        for child in body.findall("body"):
            walk(child, [*static, body.get("name")])

    for body in robot_model.worldbody.findall("body"):
        walk(body, [])
    for static, moving in pairs:
        robot_model.contact.append(robot_model.contact.makeelement("exclude", {"body1": static, "body2": moving}))


@contextmanager
def _spec_errors(robot: str) -> Iterator[None]:
    """An arm from a spec that robosuite cannot build is one RtcnError naming its spec, not robosuite's
    traceback (an MJCF file not in robosuite's robot-model form, a joint count robosuite disagrees with)."""
    if robot not in SPEC_ARMS:
        yield
        return
    try:
        yield
    except RtcnError:
        raise
    except Exception as err:  # robosuite raises AssertionError, KeyError, ValueError... for a malformed model
        spec = SPEC_ARMS[robot]
        source = f"robot {spec.robot}" if spec.robot else f"MJCF {spec.mjcf}"
        raise RtcnError(
            f"arm spec {robot!r} ({source}) does not build in robosuite: {type(err).__name__}: {err}; an MJCF "
            "arm needs robosuite's robot-model form (a base body, a motor per arm joint, a right_hand body)"
        ) from err


@dataclass
class Frame:
    """What one control step yields: the rendered views and the arm's achieved state."""

    images: dict[str, np.ndarray]  # camera -> (H, W, 3) uint8, upright
    state: np.ndarray  # (8,) 7 arm joint slots (0 past the arm's joints) + gripper opening in [0, 1]
    eef_pos: np.ndarray  # (3,) world frame, metres
    eef_quat: np.ndarray  # (4,) world frame, (x, y, z, w)
    joint_pos: np.ndarray  # (J, 3) world frame, metres: each of the arm's J joints' axis anchor, base first


def robot_geom_mask(model: mujoco.MjModel) -> np.ndarray:
    """(ngeom,) bool: the geoms of the arm, its gripper and its mount (by robosuite's body-name prefixes)."""
    bodies = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in model.geom_bodyid]
    return np.array([name.startswith(ROBOT_BODY_PREFIXES) for name in bodies])


class ArmSim:
    """One robosuite arm under absolute world-frame OSC_POSE, rendering the given cameras each step.

    `appearance="silhouette"` draws the arm as its segmentation mask in one flat colour (ROBOT_APPEARANCES);
    `gripper` puts another gripper of rtcn.robots.ALL_GRIPPERS on the arm (None: its own), as `collect --grippers
    mixed` does.
    `reflections=False` turns off MuJoCo's planar reflections, which draw the scene a second time mirrored:
    a quarter to 40% of a render on the software renderer, for about 2% of the pixels (docs/RESULTS.md,
    "Render cost: planar reflections"). `link_scales` rescales every link of the arm (rtcn.sim.embodiment), as
    `collect --embodiment scaled` does per episode. `mesh_detail="full"` draws robosuite's own visual meshes
    instead of their simplified copies (rtcn.sim.meshes); the physics is the same either way.
    """

    def __init__(
        self,
        robot: str,
        cameras: list[str],
        image_size: int,
        control_freq: int = 20,
        kp: float = DEFAULT_KP,
        render: bool = True,
        appearance: str = "rendered",
        gripper: str | None = None,
        reflections: bool = True,
        link_scales: list[float] | None = None,
        mesh_detail: str = "simplified",
        arm_design: ArmDesign | None = None,
    ):
        check_choice("robot", robot, ROBOTS)
        if robot == GENERATED and arm_design is None:
            raise RtcnError(
                f"robot {GENERATED} is a new arm every episode, built from the design its episode records; it "
                f"cannot be built without one: choose an arm of {', '.join(r for r in ROBOTS if r != GENERATED)}"
            )
        if robot != GENERATED and arm_design is not None:
            raise RtcnError(f"an arm design (rtcn.sim.arm_design) builds robot {GENERATED}, not {robot}")
        if arm_design is not None:
            gripper = arm_design.gripper
        check_choice("mesh detail", mesh_detail, MESH_DETAILS)
        check_choice("robot appearance", appearance, ROBOT_APPEARANCES)
        self.gripper = OWN_GRIPPERS[robot] if gripper is None else check_choice("gripper", gripper, ALL_GRIPPERS)
        for cam in cameras:
            check_choice("camera", cam, [*CAMERAS, *RIG_CAMERAS])
        check_positive("image size", image_size)
        check_positive("control frequency", control_freq)
        self.robot, self.cameras, self.image_size = robot, list(cameras), image_size
        self.link_scales, self.arm_design = link_scales, arm_design
        self.render = render and bool(cameras)

        config = load_composite_controller_config(controller="BASIC", robot=robot)
        arm = (
            config["body_parts"]["right"] if "right" in config["body_parts"] else config["body_parts"]["arms"]["right"]
        )
        arm.update(input_type="absolute", input_ref_frame="world", kp=kp, kp_limits=[0, max(1000, kp)])
        if robot in SPEC_ARMS:
            ensure_model(SPEC_ARMS[robot])
        with building(arm_design) if arm_design is not None else nullcontext(), _spec_errors(robot):
            self.env = RtcnTable(
                robots=robot,
                gripper_types=self.gripper,
                controller_configs=config,
                has_renderer=False,
                has_offscreen_renderer=self.render,
                use_camera_obs=self.render,
                camera_names=self.cameras if self.render else [],
                camera_heights=image_size,
                camera_widths=image_size,
                control_freq=control_freq,
                horizon=10**9,
                ignore_done=True,
                hard_reset=False,
                initialization_noise=None,
                link_scales=link_scales,
                mesh_detail=mesh_detail,
            )
        self._arm = self.env.robots[0]
        if robot in HOME_QPOS:
            self._arm.init_qpos = np.array(HOME_QPOS[robot])  # the arm's model's own home does not hold it down
        self._eef_site = self.env.sim.model.site_name2id(self._arm.gripper["right"].important_sites["grip_site"])
        self._arm_qpos_idx = np.asarray(self._arm._ref_joint_pos_indexes)
        self._arm_joint_ids = [self.env.sim.model.joint_name2id(joint) for joint in self._arm.robot_joints]
        if arm_design is not None or (robot in SPEC_ARMS and SPEC_ARMS[robot].home_qpos is None):
            # its home: solved on the model as built, gripper included (a spec may give its own instead)
            sim = self.env.sim
            dofs = np.asarray(self._arm._ref_joint_vel_indexes)
            self._arm.init_qpos = solve_home(sim.model._model, sim.data._data, self._arm_qpos_idx, dofs, self._eef_site)
        with _spec_errors(robot):  # a spec's home of another length than its model's joints fails here
            self._obs = self.env.reset()
        joints = arm_design.joints if arm_design is not None else ARM_JOINTS[robot]
        if len(self._arm_qpos_idx) != joints:
            said = "its spec says" if robot in SPEC_ARMS else "its model says"
            raise RtcnError(f"{robot} has {len(self._arm_qpos_idx)} arm joints; {said} {joints}")
        grip_joints = self._arm.gripper["right"].joints
        model = self.env.sim.model
        ids = [model.joint_name2id(j) for j in grip_joints]
        self._grip_qpos_idx = np.asarray([model.jnt_qposadr[i] for i in ids])
        self._grip_range = model.jnt_range[ids].astype(np.float64)
        # How many gripper commands robosuite takes: rtcn's one command is repeated to that (UMIGripper: 2).
        self._grip_dof = self._arm.gripper["right"].dof
        self.hold_rotvec = self._current_rotvec()
        self._silhouette = appearance == "silhouette"
        self._robot_geoms = robot_geom_mask(model._model)
        if self.render and not reflections:
            self.sim._render_context_offscreen.scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0

    @property
    def sim(self):
        return self.env.sim

    def reset(self) -> Frame:
        """Back to the arm's home pose; the held orientation is the home pose's (gripper down)."""
        self._make_current()
        self._obs = self.env.reset()
        self.hold_rotvec = self._current_rotvec()
        return self.frame()

    def step(self, target_pos: np.ndarray, gripper: float) -> Frame:
        """Command an absolute world-frame eef position (m) and gripper in [-1 open, 1 closed]."""
        action = np.concatenate(
            [np.asarray(target_pos, dtype=np.float64), self.hold_rotvec, [gripper] * self._grip_dof]
        )
        self._make_current()
        self._obs, _, _, _ = self.env.step(action)
        return self.frame()

    def _make_current(self) -> None:
        """Make this simulator's GL context the one rendered into. robosuite's render uses whichever context
        is current, and a context becomes current only when it is created: with several simulators alive
        (rtcn.sim.replay.SimPool keeps one per target arm), one arm's scene was drawn with the last-built
        one's context and came out wrong (its table missing, most pixels off)."""
        context = self.env.sim._render_context_offscreen if self.render else None
        if context is not None:
            context.gl_ctx.make_current()

    @contextmanager
    def cameras_off(self) -> Iterator[None]:
        """Steps inside render nothing, for unrecorded moves such as the settle before a replay; physics, and
        the images after, are the same as with the cameras on.

        Each camera observable's sensor is swapped for a blank image and back: robosuite's own switch
        (`enabled`) resets the observable's sampling clock, and the first frame after it comes back empty.
        """
        if not self.render:
            yield
            return
        blank = np.zeros((self.image_size, self.image_size, 3), dtype=np.uint8)
        with self._camera_sensors(lambda _cam, _render: lambda _cache: blank):
            self.render = False
            try:
                yield
            finally:
                self.render = True

    def before_render(self, hook: Callable[[str], None]) -> AbstractContextManager[None]:
        """Inside, `hook(camera)` runs right before each camera renders (a per-camera colour draw)."""

        def wrap(cam: str, render: Callable) -> Callable:
            def sense(cache):
                hook(cam)
                return render(cache)

            return sense

        return self._camera_sensors(wrap)

    @contextmanager
    def _camera_sensors(self, make: Callable[[str, Callable], Callable]) -> Iterator[None]:
        """Swap each camera observable's sensor for `make(camera, sensor)` and back (robosuite's
        `modify_observable`; the sensor keeps its modality)."""
        if not self.render:
            yield
            return
        names = {cam: f"{cam}_image" for cam in self.cameras}
        originals = {cam: self.env._observables[name]._sensor for cam, name in names.items()}
        for cam, name in names.items():
            swapped = sensor(modality=originals[cam].__modality__)(make(cam, originals[cam]))
            self.env.modify_observable(name, "sensor", swapped)
        try:
            yield
        finally:
            for cam, name in names.items():
                self.env.modify_observable(name, "sensor", originals[cam])

    def frame(self) -> Frame:
        data = self.sim.data
        qpos = data.qpos
        grip = (qpos[self._grip_qpos_idx] - self._grip_range[:, 0]) / np.maximum(np.ptp(self._grip_range, axis=1), 1e-9)
        images = {cam: np.ascontiguousarray(self._obs[f"{cam}_image"]) for cam in self.cameras} if self.render else {}
        if self._silhouette:
            for cam, image in images.items():
                image[self.robot_pixels(cam)] = SILHOUETTE_RGB
        joints = np.zeros(N_ARM_JOINTS)
        joints[: len(self._arm_qpos_idx)] = qpos[self._arm_qpos_idx]
        quat = Rotation.from_matrix(data.site_xmat[self._eef_site].reshape(3, 3)).as_quat()
        return Frame(
            images=images,
            state=np.concatenate([joints, [np.clip(grip.mean(), 0.0, 1.0)]]).astype(np.float32),
            eef_pos=np.array(data.site_xpos[self._eef_site], dtype=np.float32),
            eef_quat=quat.astype(np.float32),
            joint_pos=np.array(data.xanchor[self._arm_joint_ids], dtype=np.float32),
        )

    def place_cameras(self, rig: dict[str, CameraSpec]) -> None:
        """Put these cameras (rtcn.sim.cameras.draw_rig) where their specs say, from the next render on."""
        model = self.sim.model._model
        for name, spec in rig.items():
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
            if i < 0:
                raise RtcnError(f"camera {name!r} is not in this simulator; its cameras: {', '.join(self.cameras)}")
            model.cam_pos[i], model.cam_quat[i] = spec_pose(spec)
            model.cam_fovy[i] = spec.fovy
        mujoco.mj_forward(model, self.sim.data._data)  # the cameras' world poses, for camera_geometry before a step

    def camera_geometry(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Each camera's (intrinsics, extrinsics) (rtcn.geometry) as the last step rendered it, the
        randomization's jitter included: MuJoCo computes the poses in the same kinematics pass as the arm's."""
        model, data = self.sim.model, self.sim.data
        geometry = {}
        for cam in self.cameras:
            i = model.camera_name2id(cam)
            size = self.image_size
            geometry[cam] = mujoco_camera(data.cam_xpos[i], data.cam_xmat[i], float(model.cam_fovy[i]), size, size)
        return geometry

    def render_image(self, camera: str) -> np.ndarray:
        """(H, W, 3) uint8: `camera` drawn at the current state, outside a step, upright as frames are (what
        benchmarks/render_cost.py times and compares)."""
        self._make_current()
        size = self.image_size
        return self.sim.render(camera_name=camera, width=size, height=size, depth=False)[::-1]

    def robot_pixels(self, camera: str) -> np.ndarray:
        """(H, W) bool: where `camera` sees a geom of the arm, from MuJoCo's segmentation render of the same
        camera and state (rows flipped to the images' upright convention)."""
        self._make_current()
        size = self.image_size
        seg = self.sim.render(camera_name=camera, width=size, height=size, depth=False, segmentation=True)[::-1]
        return (seg[..., 0] == mujoco.mjtObj.mjOBJ_GEOM) & self._robot_geoms[np.maximum(seg[..., 1], 0)]

    def _current_rotvec(self) -> np.ndarray:
        xmat = self.sim.data.site_xmat[self._eef_site].reshape(3, 3)
        return Rotation.from_matrix(xmat).as_rotvec()

    def close(self) -> None:
        """robosuite's MjSim.free() ends in a full gc.collect(), which walks every object of the process: half a
        million once torch and LeRobot are loaded, paid again for each episode of generated arms (a simulator each).
        The simulator's renderer context and buffers go by reference counting as free() drops them, so the objects alive before
        the close are frozen out of that collection: the same things freed, 28x faster (benchmarks/sim_close.py).
        (The unfreeze also returns the few hundred objects CPython freezes at start-up to the oldest generation:
        they are alive, so a full collection only walks them too.)"""
        gc.freeze()
        try:
            self.env.close()
        finally:
            gc.unfreeze()

    def __enter__(self) -> "ArmSim":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
