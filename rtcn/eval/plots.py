"""The report's figures, drawn on bare `Figure` objects so no GUI backend or pyplot state is involved."""

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from rtcn.eval.embedding_metrics import cosine_similarity_matrix, pca_3d

AXES = ("x", "y", "z")


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def plot_loss_curves(curves: dict[str, tuple[list[int], list[float]]], path: Path) -> Path:
    """One line per logged loss (name -> (steps, values)); log scale when every value is positive."""
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    for name, (steps, values) in sorted(curves.items()):
        ax.plot(steps, values, marker="o" if len(steps) < 20 else None, markersize=3, label=name)
    values = [v for _, vs in curves.values() for v in vs]
    if values and min(values) > 0:
        ax.set_yscale("log")
    ax.set_xlabel("training step")
    ax.set_ylabel("loss")
    ax.set_title("lerobot-train losses")
    if curves:
        ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_error_heatmap(errors_cm: np.ndarray, sources: list[str], targets: list[str], path: Path, title: str) -> Path:
    """Source robot (rows) x target robot (columns) matrix of errors in cm, NaN where not evaluated."""
    errors_cm = np.asarray(errors_cm, dtype=np.float64)
    fig = Figure(figsize=(1.3 * len(targets) + 2.2, 1.1 * len(sources) + 1.6))
    ax = fig.add_subplot()
    image = ax.imshow(np.ma.masked_invalid(errors_cm), cmap="viridis")
    fig.colorbar(image, ax=ax, label="cm")
    ax.set_xticks(range(len(targets)), targets)
    ax.set_yticks(range(len(sources)), sources)
    ax.set_xlabel("target robot (imitates)")
    ax.set_ylabel("source robot (watched)")
    finite = errors_cm[np.isfinite(errors_cm)]
    mid = (finite.min() + finite.max()) / 2 if finite.size else 0.0
    for i in range(len(sources)):
        for j in range(len(targets)):
            if np.isfinite(errors_cm[i, j]):
                colour = "black" if errors_cm[i, j] > mid else "white"
                ax.text(j, i, f"{errors_cm[i, j]:.1f}", ha="center", va="center", color=colour)
    ax.set_title(title)
    return _save(fig, path)


def plot_paths(paths: dict[str, np.ndarray], fps: float, path: Path, title: str) -> Path:
    """Per-axis end-effector paths (label -> (T, 3) metres) over time, in cm."""
    fig = Figure(figsize=(6.4, 6.0))
    axes = fig.subplots(3, 1, sharex=True)
    for label, xyz in paths.items():
        t = np.arange(len(xyz)) / fps
        for k, ax in enumerate(axes):
            ax.plot(t, 100.0 * np.asarray(xyz)[:, k], label=label)
    for k, ax in enumerate(axes):
        ax.set_ylabel(f"{AXES[k]} (cm)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path)


def plot_embedding_pca(embeddings: np.ndarray, path: Path, title: str) -> Path:
    """3-D PCA of one video's embeddings, points coloured by frame index: a good TCN draws a smooth curve."""
    proj = pca_3d(embeddings)
    fig = Figure(figsize=(5.5, 5.0))
    ax = fig.add_subplot(projection="3d")
    ax.plot(proj[:, 0], proj[:, 1], proj[:, 2], color="grey", alpha=0.4, linewidth=0.8)
    points = ax.scatter(proj[:, 0], proj[:, 1], proj[:, 2], c=np.arange(len(proj)), cmap="viridis", s=14)
    fig.colorbar(points, ax=ax, label="frame", shrink=0.7)
    ax.set_xlabel("PC 1")
    ax.set_ylabel("PC 2")
    ax.set_zlabel("PC 3")
    ax.set_title(title)
    return _save(fig, path)


def plot_similarity_matrix(embeddings: np.ndarray, path: Path, title: str) -> Path:
    """Frame-by-frame cosine similarity of one video's embeddings: a bright diagonal band = smooth time."""
    fig = Figure(figsize=(5.2, 4.4))
    ax = fig.add_subplot()
    image = ax.imshow(cosine_similarity_matrix(embeddings), cmap="magma", vmin=-1.0, vmax=1.0)
    fig.colorbar(image, ax=ax, label="cosine similarity")
    ax.set_xlabel("frame")
    ax.set_ylabel("frame")
    ax.set_title(title)
    return _save(fig, path)
