"""The LeRobotDataset features rtcn writes: one place, read by the collector, the policy and the eval."""

from typing import Any

IMAGE_KEY_PREFIX = "observation.images."
STATE = "observation.state"  # 7 arm joint slots (rad; 0 past the arm's joints) + gripper opening in [0, 1]
EEF_POS = "observation.eef_pos"  # achieved end-effector position, world frame, metres
EEF_QUAT = "observation.eef_quat"  # achieved end-effector orientation, world frame, (x, y, z, w)
ROBOT_INDEX = "observation.robot_index"  # index into rtcn.robots.ROBOTS
ACTION = "action"  # commanded absolute world-frame end-effector position (m) + gripper command in [-1, 1]

N_ARM_JOINTS = 7  # joint slots of observation.state: the most any arm has (rtcn.robots.ARM_JOINTS)
STATE_NAMES = [f"joint_{i}" for i in range(N_ARM_JOINTS)] + ["gripper"]
ACTION_NAMES = ["x", "y", "z", "gripper"]


def image_key(camera: str) -> str:
    return f"{IMAGE_KEY_PREFIX}{camera}"


def camera_from_key(key: str) -> str:
    return key.removeprefix(IMAGE_KEY_PREFIX)


def make_features(cameras: list[str], image_size: int) -> dict[str, dict[str, Any]]:
    """Feature spec passed to `LeRobotDataset.create`."""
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
    return features
