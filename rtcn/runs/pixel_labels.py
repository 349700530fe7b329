"""Clicked gripper pixels for `rtcn adapt --pixel-labels`: a user's labels of a video without a simulator's.

The file is JSON, pixels in the recorded image's pixels (rtcn.geometry: u right, v down, (0, 0) the top-left
corner), frames counted from each episode's first (0):

    {"labels": [{"episode": 3, "frame": 12, "camera": "front", "pixel": [31.5, 20.0]}, ...]}

`read_pixel_labels` checks every entry against the dataset and the policy and turns them into the policy's
`pixel_labels` rows (dataset frame index, camera position in the policy's cameras, u, v).
"""

import json
from pathlib import Path

import numpy as np

from rtcn.data.index import DatasetIndex
from rtcn.errors import RtcnError

FIELDS = ("episode", "frame", "camera", "pixel")


def read_pixel_labels(path: Path, index: DatasetIndex, episodes: list[int], cameras: list[str]) -> list[list[float]]:
    """The file's clicks as policy rows; one RtcnError naming the first bad entry (and what is valid)."""
    try:
        labels = json.loads(Path(path).read_text())["labels"]
        if not isinstance(labels, list) or not labels:
            raise ValueError("no labels")
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise RtcnError(
            f"--pixel-labels {path}: not a file of clicked pixels ({err}); expected JSON "
            '{"labels": [{"episode": E, "frame": F, "camera": CAM, "pixel": [U, V]}, ...]}'
        ) from None
    starts = np.concatenate([[0], np.cumsum(index.lengths)])
    rows = []
    for n, label in enumerate(labels):
        where = f"--pixel-labels {path}, label {n}"
        if not isinstance(label, dict) or set(label) != set(FIELDS):
            raise RtcnError(f"{where}: needs exactly the keys {', '.join(FIELDS)}, got {label!r}")
        episode, frame, camera, pixel = (label[key] for key in FIELDS)
        if episode not in episodes:
            raise RtcnError(f"{where}: episode {episode} is not one of --episodes {' '.join(map(str, episodes))}")
        if not isinstance(frame, int) or not 0 <= frame < index.lengths[episode]:
            raise RtcnError(
                f"{where}: frame {frame!r} is not in episode {episode} (frames 0..{index.lengths[episode] - 1})"
            )
        if camera not in cameras:
            raise RtcnError(f"{where}: unknown camera {camera!r}; the policy reads {', '.join(cameras)}")
        size = index.image_size
        if not (isinstance(pixel, list) and len(pixel) == 2 and all(0 <= float(x) < size for x in pixel)):
            raise RtcnError(f"{where}: pixel {pixel!r} is not [u, v] inside the {size}x{size} image")
        rows.append([int(starts[episode] + frame), cameras.index(camera), float(pixel[0]), float(pixel[1])])
    return rows
