"""Write frame stacks to mp4 (H.264 through PyAV) and GIF, tile views, and label side-by-side panels."""

from pathlib import Path

import imageio.v3 as iio
import numpy as np
from PIL import Image, ImageDraw

LABEL_HEIGHT = 14


def tile_views(views: list[np.ndarray]) -> np.ndarray:
    """Concatenate (T, H, W, 3) stacks of equal T and H along width."""
    return np.concatenate(views, axis=2)


def mark_pixel(frame: np.ndarray, pixel: np.ndarray, rgb: tuple[int, int, int] = (255, 0, 255)) -> np.ndarray:
    """A copy of the (H, W, 3) frame with a small cross at `pixel` (u, v: rtcn.geometry's continuous pixels)."""
    image = Image.fromarray(np.ascontiguousarray(frame))
    u, v = float(pixel[0]), float(pixel[1])
    arm = max(2.0, frame.shape[0] / 32)
    draw = ImageDraw.Draw(image)
    draw.line([(u - arm, v), (u + arm, v)], fill=rgb)
    draw.line([(u, v - arm), (u, v + arm)], fill=rgb)
    return np.asarray(image)


def resize_frames(frames: np.ndarray, size: int) -> np.ndarray:
    """(T, H, W, 3) uint8 -> (T, size, size, 3): bilinear, unchanged when already that size."""
    frames = np.asarray(frames, dtype=np.uint8)
    if frames.shape[1:3] == (size, size):
        return frames
    return np.stack([np.asarray(Image.fromarray(f).resize((size, size), Image.BILINEAR)) for f in frames])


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
    return tile_views([_labelled(np.asarray(v, dtype=np.uint8), k) for k, v in panels.items()])


def write_videos(frames: np.ndarray, mp4: Path, gif: Path, fps: int, gif_scale: int = 2) -> tuple[Path, Path]:
    """The mp4 as rendered, and a GIF upscaled `gif_scale` times (nearest) so 64 px renders stay readable."""
    big = np.repeat(np.repeat(frames, gif_scale, axis=1), gif_scale, axis=2)
    return write_mp4(mp4, frames, fps), write_gif(gif, big, fps)
