"""Shared fixtures: tiny datasets collected for real (robosuite + EGL rendering + LeRobotDataset v3)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from rtcn.collect import CollectConfig, collect_dataset  # noqa: E402

TINY_REPO_ID = "local/rtcn_tiny"
TINY_FRAMES = 20


def collect_tiny(root: Path, repo_id: str = TINY_REPO_ID, **overrides) -> tuple[str, Path]:
    """A few real frames per arm at 64 px, two cameras; overrides go to CollectConfig."""
    params = dict(episodes=1, frames=TINY_FRAMES, image_size=64, cameras=["front", "side"], seed=0) | overrides
    collect_dataset(CollectConfig(root=root, repo_id=repo_id, **params), show_progress=False)
    return repo_id, root


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> tuple[str, Path]:
    """4 robots x 1 episode x 20 frames, 64 px, cameras front + side, randomized every frame."""
    return collect_tiny(tmp_path_factory.mktemp("tiny") / "dataset")
