"""Side-by-side videos of the watched robot and its imitator, each panel labelled with its robot."""

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from rtcn import video

LABEL_HEIGHT = 14


def _labelled(frames: np.ndarray, label: str) -> np.ndarray:
    """Prepend a black strip with `label` above each (H, W, 3) frame."""
    t, _, w, _ = frames.shape
    strip = Image.new("RGB", (w, LABEL_HEIGHT))
    ImageDraw.Draw(strip).text((2, 1), label, fill=(255, 255, 255))
    strip = np.broadcast_to(np.asarray(strip), (t, LABEL_HEIGHT, w, 3))
    return np.concatenate([strip, frames], axis=1)


def side_by_side(panels: dict[str, np.ndarray]) -> np.ndarray:
    """label -> (T, H, W, 3) uint8 videos of equal length and height -> one (T, H + label, sum W, 3) video."""
    lengths = {len(v) for v in panels.values()}
    if len(lengths) != 1:
        raise ValueError(f"side-by-side panels need equal lengths, got {sorted(lengths)}")
    return video.tile_views([_labelled(np.asarray(v, dtype=np.uint8), k) for k, v in panels.items()])


def write_videos(frames: np.ndarray, mp4: Path, gif: Path, fps: int, gif_scale: int = 2) -> tuple[Path, Path]:
    """The mp4 as rendered, and a GIF upscaled `gif_scale` times (nearest) so 64 px renders stay readable."""
    big = np.repeat(np.repeat(frames, gif_scale, axis=1), gif_scale, axis=2)
    return video.write_mp4(mp4, frames, fps), video.write_gif(gif, big, fps)
