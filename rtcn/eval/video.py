"""Side-by-side videos of the watched robot and its imitator: an mp4 to keep, a small GIF for the report."""

from pathlib import Path

import imageio.v3 as iio
import numpy as np
from PIL import Image, ImageDraw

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
    return np.concatenate([_labelled(np.asarray(v, dtype=np.uint8), k) for k, v in panels.items()], axis=2)


def write_mp4(frames: np.ndarray, path: Path, fps: float) -> Path:
    """H.264 through PyAV; frame size padded to even numbers as yuv420p requires."""
    t, h, w, _ = frames.shape
    frames = np.pad(frames, ((0, 0), (0, h % 2), (0, w % 2), (0, 0)))
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, frames, plugin="pyav", codec="libx264", fps=fps, out_pixel_format="yuv420p")
    return path


def write_gif(frames: np.ndarray, path: Path, fps: float, scale: int = 2) -> Path:
    """Looping GIF, upscaled by `scale` (nearest) so 64 px renders stay readable in a report."""
    frames = np.repeat(np.repeat(frames, scale, axis=1), scale, axis=2)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, frames, plugin="pillow", duration=1000.0 / fps, loop=0)
    return path
