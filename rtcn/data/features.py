"""The LeRobotDataset features rtcn writes: one place, read by the collector, the policy and the eval."""

from typing import Any

IMAGE_KEY_PREFIX = "observation.images."
STATE = "observation.state"  # 7 arm joint slots (rad; 0 past the arm's joints) + gripper opening in [0, 1]
EEF_POS = "observation.eef_pos"  # achieved end-effector position, world frame, metres
EEF_QUAT = "observation.eef_quat"  # achieved end-effector orientation, world frame, (x, y, z, w)
ROBOT_INDEX = "observation.robot_index"  # index into rtcn.robots.ROBOTS
ACTION = "action"  # commanded absolute world-frame end-effector position (m) + gripper command in [-1, 1]
# Per camera and frame, as rendered (camera jitter included), in rtcn.geometry's conventions:
CAMERA_KEY_PREFIX = "observation.cameras."
EEF_PIXEL = "eef_pixel"  # (u, v): the end-effector's projected pixel in the recorded image
EEF_IN_VIEW = "eef_in_view"  # 1 where that pixel is inside the image (in front of the camera), else 0
INTRINSICS = "intrinsics"  # (fx, fy, cx, cy), pixels of the recorded image
EXTRINSICS = "extrinsics"  # world-to-camera [R | t], row-major (3, 4); camera x right, y down, z forward
CAMERA_LABEL_NAMES: dict[str, list[str]] = {
    EEF_PIXEL: ["u", "v"],
    EEF_IN_VIEW: ["in_view"],
    INTRINSICS: ["fx", "fy", "cx", "cy"],
    EXTRINSICS: [f"r{i}{j}" if j < 3 else f"t{i}" for i in range(3) for j in range(4)],
}
N_ARM_JOINTS = 7  # joint slots of observation.state: the most any arm has (rtcn.robots.ARM_JOINTS)
# Per camera and frame, every arm joint along the chain (its axis anchor, base first), slot by slot as
# observation.state's joints; slots past the arm's joints are (0, 0) and not in view. Datasets written before
# them lack them; only the keypoint reader's joint heatmaps (policy.joint_keypoints) read them.
JOINT_PIXELS = "joint_pixels"  # (u, v) of each joint slot, pixels of the recorded image
JOINT_IN_VIEW = "joint_in_view"  # 1 where that joint is an arm joint and its pixel inside the image, else 0
JOINT_LABEL_NAMES: dict[str, list[str]] = {
    JOINT_PIXELS: [f"{axis}{i}" for i in range(N_ARM_JOINTS) for axis in ("u", "v")],
    JOINT_IN_VIEW: [f"in_view{i}" for i in range(N_ARM_JOINTS)],
}
STATE_NAMES = [f"joint_{i}" for i in range(N_ARM_JOINTS)] + ["gripper"]
ACTION_NAMES = ["x", "y", "z", "gripper"]


def image_key(camera: str) -> str:
    return f"{IMAGE_KEY_PREFIX}{camera}"


def camera_from_key(key: str) -> str:
    return key.removeprefix(IMAGE_KEY_PREFIX)


def camera_label_key(camera: str, label: str) -> str:
    """`observation.cameras.<camera>.<label>`, one of CAMERA_LABEL_NAMES."""
    return f"{CAMERA_KEY_PREFIX}{camera}.{label}"


def camera_label_keys(cameras: list[str]) -> list[str]:
    """Every camera label feature of these cameras (CAMERA_LABEL_NAMES), camera by camera."""
    return [camera_label_key(cam, label) for cam in cameras for label in CAMERA_LABEL_NAMES]


def joint_label_keys(cameras: list[str]) -> list[str]:
    """Every joint label feature of these cameras (JOINT_LABEL_NAMES), camera by camera."""
    return [camera_label_key(cam, label) for cam in cameras for label in JOINT_LABEL_NAMES]


def label_size(label: str) -> int:
    """Values per frame of one camera label (CAMERA_LABEL_NAMES or JOINT_LABEL_NAMES)."""
    return len((CAMERA_LABEL_NAMES | JOINT_LABEL_NAMES)[label])


def make_camera_label_features(cameras: list[str]) -> dict[str, dict[str, Any]]:
    """The per-camera label features: where the end-effector and the arm's joints are in each image and the
    camera that saw them."""
    return {
        camera_label_key(cam, label): {"dtype": "float32", "shape": (len(names),), "names": names}
        for cam in cameras
        for label, names in (CAMERA_LABEL_NAMES | JOINT_LABEL_NAMES).items()
    }


def make_features(cameras: list[str], image_size: int) -> dict[str, dict[str, Any]]:
    """Feature spec passed to `LeRobotDataset.create` (datasets written before the camera labels lack
    `make_camera_label_features`; they are otherwise the same)."""
    features: dict[str, dict[str, Any]] = {
        image_key(cam): {
            "dtype": "video",
            "shape": (image_size, image_size, 3),
            "names": ["height", "width", "channels"],
        }
        for cam in cameras
    }
    features[STATE] = {"dtype": "float32", "shape": (len(STATE_NAMES),), "names": STATE_NAMES}
    features[EEF_POS] = {"dtype": "float32", "shape": (3,), "names": ["x", "y", "z"]}
    features[EEF_QUAT] = {"dtype": "float32", "shape": (4,), "names": ["qx", "qy", "qz", "qw"]}
    features[ROBOT_INDEX] = {"dtype": "int64", "shape": (1,), "names": ["robot_index"]}
    features[ACTION] = {"dtype": "float32", "shape": (len(ACTION_NAMES),), "names": ACTION_NAMES}
    return features | make_camera_label_features(cameras)
