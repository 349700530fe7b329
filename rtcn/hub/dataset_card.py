"""The Hub dataset card of a collected dataset: rtcn's description rendered into LeRobot's card template.

`rtcn card` and `rtcn push` build the card with the same function, so what a user reads locally is
byte for byte what `LeRobotDataset.push_to_hub` uploads as README.md.
"""

from pathlib import Path
from typing import Any

from huggingface_hub import DatasetCard
from lerobot.datasets.utils import create_lerobot_dataset_card

from rtcn.configs.hub import CardConfig
from rtcn.data.features import (
    ACTION,
    CAMERA_KEY_PREFIX,
    EEF_IN_VIEW,
    EEF_PIXEL,
    EEF_POS,
    EEF_QUAT,
    EXTRINSICS,
    IMAGE_KEY_PREFIX,
    INTRINSICS,
    JOINT_IN_VIEW,
    JOINT_PIXELS,
    ROBOT_INDEX,
    STATE,
    camera_from_key,
)
from rtcn.data.layout import collection_embodiment
from rtcn.data.summary import DatasetSummary, summarize
from rtcn.errors import RtcnError
from rtcn.hub.cards import CITATIONS, render
from rtcn.robots import FIXED_ROBOTS

DATASET_TEMPLATE = "rtcn_dataset.md"
BASE_TAGS = ["rtcn", "robosuite", "simulation", "time-contrastive-networks", "imitation-from-video"]
TCN_PAPER = "[Time-Contrastive Networks: Self-Supervised Learning from Video](https://arxiv.org/abs/1704.06888)"

# What each column means, in the frame and units a user needs; image columns are described per camera.
FEATURE_MEANINGS: dict[str, str] = {
    STATE: "7 arm joint positions (rad), then gripper opening normalised to [0, 1]",
    EEF_POS: "achieved end-effector position (x, y, z), world frame, metres",
    EEF_QUAT: "achieved end-effector orientation, world frame, quaternion (x, y, z, w)",
    ROBOT_INDEX: "which arm: index into rtcn.robots.ROBOTS",
    ACTION: "commanded absolute end-effector target (x, y, z), world frame, metres; gripper (-1 open, 1 closed)",
    "timestamp": "seconds since the episode start",
    "frame_index": "frame number within the episode",
    "episode_index": "episode number",
    "index": "frame number within the dataset",
    "task_index": "index into meta/tasks.parquet (one task per robot)",
}


# The per-camera labels (`observation.cameras.<camera>.<label>`), as rendered that frame; {} is the camera.
CAMERA_LABEL_MEANINGS: dict[str, str] = {
    EEF_PIXEL: "end-effector's projected pixel (u, v) in camera `{}`'s image (u right, v down, from the top-left corner)",
    EEF_IN_VIEW: "1 where that pixel is inside camera `{}`'s image, else 0",
    INTRINSICS: "camera `{}`'s intrinsics (fx, fy, cx, cy), pixels",
    EXTRINSICS: "camera `{}`'s world-to-camera [R | t], row-major 3 x 4, OpenCV axes (x right, y down, z forward)",
    JOINT_PIXELS: "each arm joint's projected pixel (u0, v0, ..., u6, v6) in camera `{}`'s image, base first; (0, 0) "
    "past the arm's joints or outside the image",
    JOINT_IN_VIEW: "1 per joint slot where that joint's pixel is inside camera `{}`'s image, else 0",
}


def randomization(collection: dict) -> str:
    """The schedule and, where the collection records them, its parts: `every-frame (colours, lighting, camera)`."""
    if collection["randomize"] == "none" or not collection.get("randomize_parts"):
        return collection["randomize"]
    return f"{collection['randomize']} ({', '.join(collection['randomize_parts'])})"


def feature_rows(summary: DatasetSummary) -> list[dict[str, str]]:
    rows = []
    for key, feature in summary.features.items():
        if key.startswith(IMAGE_KEY_PREFIX):
            meaning = f"RGB frames of camera `{camera_from_key(key)}` (height, width, channels)"
        elif key in FEATURE_MEANINGS:
            meaning = FEATURE_MEANINGS[key]
        elif key.startswith(CAMERA_KEY_PREFIX) and key.rsplit(".", 1)[1] in CAMERA_LABEL_MEANINGS:
            camera, label = key.removeprefix(CAMERA_KEY_PREFIX).rsplit(".", 1)
            meaning = CAMERA_LABEL_MEANINGS[label].format(camera)
        else:
            raise RtcnError(
                f"{summary.root}: feature {key!r} is not an rtcn feature; valid: {sorted(FEATURE_MEANINGS)}"
            )
        shape = " x ".join(str(d) for d in feature["shape"])
        rows.append({"key": key, "dtype": feature["dtype"], "shape": shape, "meaning": meaning})
    return rows


def train_command(repo_id: str) -> str:
    return (
        "lerobot-train --policy.discover_packages_path=rtcn --policy.type=tcn \\\n"
        f"  --dataset.repo_id={repo_id} --policy.push_to_hub=false --output_dir=outputs/tcn \\\n"
        "  --steps=3000 --batch_size=32 --dataset.eval_split=0.1 --eval_steps=375 --save_freq=375"
    )


def describe(summary: DatasetSummary, config: CardConfig) -> str:
    """rtcn's description section, rendered from rtcn/hub/templates/rtcn_dataset.md."""
    collection = summary.collection
    shortest, longest = summary.episode_lengths
    first_robot = next(iter(summary.episodes_per_robot))  # counted in episode order: episode 0's robot
    return render(
        DATASET_TEMPLATE,
        repo_id=config.repo_id,
        rtcn_version=collection["rtcn_version"],
        robots=list(summary.episodes_per_robot),
        first_robot=first_robot,
        replay_robot=next(robot for robot in FIXED_ROBOTS if robot != first_robot),
        episodes_per_robot=summary.episodes_per_robot,
        total_episodes=summary.total_episodes,
        total_frames=summary.total_frames,
        frames_per_episode=str(shortest) if shortest == longest else f"{shortest} to {longest}",
        fps=summary.fps,
        seconds_per_episode=longest / summary.fps,
        cameras=summary.cameras,
        image_height=summary.image_shape[0],
        image_width=summary.image_shape[1],
        video_codec=summary.video_codec,
        randomize=randomization(collection),
        robot_appearance=collection.get("robot_appearance", "rendered"),  # recorded since silhouettes exist
        mesh_detail=collection.get("mesh_detail", "full"),  # recorded since simplified meshes exist
        workspace_low=collection["workspace"]["low"],
        workspace_high=collection["workspace"]["high"],
        eef_low=summary.eef_pos_range[0],
        eef_high=summary.eef_pos_range[1],
        controller=collection["controller"],
        tracking_error_cm=collection.get("tracking_error_cm"),  # written by collectors that measure it
        path_following=collection.get("path_following"),  # recorded since the collector checks it
        redrawn=collection.get("redrawn", {}),
        embodiment=collection_embodiment(collection),
        camera_rig=collection.get("camera_rig", "named"),
        arm_specs=collection.get("arm_specs", []),  # recorded since arm specs exist
        motion=collection.get("motion"),
        seed=collection["seed"],
        size_mb=summary.size_mb,
        codebase_version=summary.codebase_version,
        feature_rows=feature_rows(summary),
        train_command=train_command(config.repo_id),
    )


def card_tags(summary: DatasetSummary, config: CardConfig) -> list[str]:
    """Tags besides LeRobot's own "LeRobot": rtcn's, one per robot, then the user's, without repeats."""
    robots = [robot.lower() for robot in summary.episodes_per_robot]
    return list(dict.fromkeys(BASE_TAGS + robots + config.tags))


def card_kwargs(summary: DatasetSummary, config: CardConfig) -> dict[str, Any]:
    """Keyword arguments of `create_lerobot_dataset_card` beyond tags, info, license and repo id."""
    return {
        "dataset_description": describe(summary, config),
        "paper": TCN_PAPER,
        "citation_bibtex": CITATIONS,
    }


def build_dataset_card(summary: DatasetSummary, config: CardConfig) -> DatasetCard:
    """The card exactly as `LeRobotDataset.push_to_hub` builds it from the same arguments."""
    return create_lerobot_dataset_card(
        tags=card_tags(summary, config),
        dataset_info=summary.info,
        license=config.license,
        repo_id=config.repo_id,
        **card_kwargs(summary, config),
    )


def write_dataset_card(root: Path, config: CardConfig, output: Path | None = None, allow_partial: bool = False) -> Path:
    """Render the card of the dataset at `root` into `output` (default `<root>/README.md`), no push."""
    summary = summarize(root, config.repo_id, allow_partial)
    output = Path(output) if output is not None else Path(root) / "README.md"
    output.parent.mkdir(parents=True, exist_ok=True)
    build_dataset_card(summary, config).save(output)
    return output
