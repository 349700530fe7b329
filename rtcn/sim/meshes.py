"""Simplified visual meshes: the arms drawn from a fifth of their triangles.

robosuite's arms are drawn from 130k-280k triangles (Panda with its mount ~170k), and on the software renderer
that, not the image size, is most of a render's cost. Each visual mesh is reduced once by quadric-error
decimation (fast-simplification) and cached per robosuite version; the geoms that collide keep robosuite's own
meshes, and only group-0 geoms carry inertia in robosuite's models (`inertiagrouprange="0 0"`), so the physics
and every path number stay bit for bit (tests/test_meshes.py).
"""

import functools
import hashlib
import os
import struct
from pathlib import Path

import fast_simplification
import mujoco
import numpy as np
import robosuite

# Each visual mesh keeps this share of its triangles; meshes of fewer than MIN_FACES are drawn as they are.
KEEP_FRACTION = 0.2
MIN_FACES = 1000
SUFFIX = "_rtcn_simplified"  # the name of a mesh asset's simplified copy
CACHE_ENV = "RTCN_CACHE_DIR"  # where the reduced meshes are kept (default ~/.cache/rtcn)


def cache_dir() -> Path:
    """The folder of this robosuite version's reduced meshes."""
    base = Path(os.environ.get(CACHE_ENV) or Path.home() / ".cache" / "rtcn")
    return base / "meshes" / f"robosuite-{robosuite.__version__}"


def read_mesh(path: str) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) float64 in the file's own frame, triangles (F, 3) int) of any mesh file MuJoCo reads.

    MuJoCo loads it (so every format it draws reads the same way); it stores the vertices moved to the mesh's
    inertial frame, so they are moved back by its mesh_pos and mesh_quat."""
    spec = mujoco.MjSpec()
    # No contacts: a flat mesh (a plate, a decal) has no convex hull to compute.
    spec.add_mesh(name="m", file=path)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="m", contype=0, conaffinity=0)
    model = spec.compile()
    start, count = model.mesh_vertadr[0], model.mesh_vertnum[0]
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.mesh_quat[0])
    vertices = model.mesh_vert[start : start + count].astype(np.float64) @ rotation.reshape(3, 3).T
    faces = model.mesh_face[model.mesh_faceadr[0] : model.mesh_faceadr[0] + model.mesh_facenum[0]]
    return vertices + model.mesh_pos[0], faces.astype(np.int64)


def weld(vertices: np.ndarray, faces: np.ndarray, tolerance: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """One vertex per position (to `tolerance` metres), degenerate triangles dropped. MuJoCo keeps an OBJ
    vertex per normal and texture coordinate, and decimation would tear the mesh open at every such seam."""
    keys = np.round(vertices / tolerance).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    return vertices[first], faces[keep]


def write_stl(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """A binary STL of the triangles, written whole under a temporary name and then renamed, so that collection
    workers sharing the cache never read half a file."""
    tri = vertices[faces].astype(np.float32)  # (F, 3, 3)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    records = np.zeros(len(faces), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")]))
    records["n"], records["v"] = normals, tri
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_bytes(b"rtcn simplified mesh".ljust(80, b" ") + struct.pack("<I", len(faces)) + records.tobytes())
    os.replace(tmp, path)


def is_whole_stl(path: Path) -> bool:
    """Whether `path` is a binary STL as long as its triangle count says: a missing, truncated or overwritten
    cache file is made again instead of failing MuJoCo's compile."""
    try:
        with path.open("rb") as f:
            head = f.read(84)
    except OSError:
        return False
    return len(head) == 84 and path.stat().st_size == 84 + 50 * struct.unpack("<I", head[80:])[0]


@functools.cache
def _digest(path: str) -> str:
    """The cache key of a mesh file: its bytes and KEEP_FRACTION, read once per process (robosuite's files do
    not change under it, and procedural arms build a simulator per episode)."""
    return hashlib.sha1(Path(path).read_bytes() + f"{KEEP_FRACTION}".encode()).hexdigest()[:20]


def simplified_file(path: str) -> str | None:
    """The cached reduced copy of the mesh file at `path` (made on first use, and again if the copy is not
    whole); None for a mesh of fewer than MIN_FACES triangles."""
    digest = _digest(path)
    folder = cache_dir()
    out, small = folder / f"{digest}.stl", folder / f"{digest}.small"
    if small.exists():
        return None
    if not is_whole_stl(out):
        folder.mkdir(parents=True, exist_ok=True)
        vertices, faces = read_mesh(path)
        if len(faces) < MIN_FACES:
            small.touch()
            return None
        vertices, faces = fast_simplification.simplify(*weld(vertices, faces), target_reduction=1 - KEEP_FRACTION)
        write_stl(out, vertices, faces)
    return str(out)


def simplify_visual_meshes(root) -> int:
    """Point every visual-only mesh geom (contype and conaffinity 0) of the MJCF tree `root` at a simplified
    copy of its mesh; robosuite's own asset stays for the geoms that collide. Returns the geoms changed."""
    asset = root.find("asset")
    meshes = {mesh.get("name"): mesh for mesh in asset.findall("mesh")}
    copies: dict[str, str | None] = {}
    changed = 0
    for geom in root.iter("geom"):
        name = geom.get("mesh")
        if name is None or geom.get("contype") != "0" or geom.get("conaffinity") != "0":
            continue
        if name not in copies:
            original = meshes[name]
            reduced = simplified_file(original.get("file"))
            copies[name] = None if reduced is None else name + SUFFIX
            if reduced is not None:
                attributes = dict(original.attrib) | {"name": name + SUFFIX, "file": reduced}
                asset.append(asset.makeelement("mesh", attributes))
        if copies[name] is not None:
            geom.set("mesh", copies[name])
            changed += 1
    used = {geom.get("mesh") for geom in root.iter("geom")}
    for name in copies:
        if name not in used:  # drawn only: MuJoCo need not load robosuite's full mesh at all
            asset.remove(meshes[name])
    return changed
