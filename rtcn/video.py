"""Write frame stacks to mp4 (H.264 through PyAV) and GIF, and tile several views side by side."""

from pathlib import Path

import imageio.v3 as iio
import numpy as np


def tile_views(views: list[np.ndarray]) -> np.ndarray:
    """Concatenate (T, H, W, 3) stacks of equal T and H along width."""
    return np.concatenate(views, axis=2)


def write_mp4(path: Path, frames: np.ndarray, fps: int) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames = np.asarray(frames, dtype=np.uint8)
    # H.264 with yuv420p needs even sides.
    h, w = frames.shape[1] // 2 * 2, frames.shape[2] // 2 * 2
    iio.imwrite(path, frames[:, :h, :w], plugin="pyav", codec="libx264", fps=fps, out_pixel_format="yuv420p")
    return path


def write_gif(path: Path, frames: np.ndarray, fps: int) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, np.asarray(frames, dtype=np.uint8), duration=1000 / fps, loop=0)
    return path
