"""Exact, dependency-light triangle-mesh file I/O.

Scenes are saved as binary little-endian PLY written directly with NumPy so a save/load
round trip is bit exact (float32 vertices, int32 faces) and fast; foreign meshes (other
PLY layouts, OBJ, ...) are read through trimesh without vertex merging so face indices
(and therefore per-face labels) keep their order.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

_FACE_DTYPE = np.dtype([("n", "u1"), ("v", "<i4", (3,))])


def write_ply(path: Path, vertices: np.ndarray, triangles: np.ndarray) -> None:
    """Write a binary PLY with float x,y,z vertices and uchar/int triangle lists."""
    v = np.ascontiguousarray(vertices, dtype="<f4")
    faces = np.empty(len(triangles), dtype=_FACE_DTYPE)
    faces["n"] = 3
    faces["v"] = np.asarray(triangles, dtype="<i4")
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment asyncscan scene\n"
        f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    with open(path, "wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(v.tobytes())
        fh.write(faces.tobytes())


def _read_own_ply(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """Fast path for PLYs in exactly the layout :func:`write_ply` produces, else None."""
    with open(path, "rb") as fh:
        data = fh.read()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply") or end < 0:
        return None
    lines = [ln.strip() for ln in data[:end].decode("ascii", errors="replace").splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("comment")]
    try:
        n_vert = int(next(ln for ln in lines if ln.startswith("element vertex")).split()[2])
        n_face = int(next(ln for ln in lines if ln.startswith("element face")).split()[2])
    except (StopIteration, IndexError, ValueError):
        return None
    expected = [
        "ply", "format binary_little_endian 1.0", f"element vertex {n_vert}", "property float x",
        "property float y", "property float z", f"element face {n_face}",
        "property list uchar int vertex_indices",
    ]
    if lines != expected:
        return None
    body = data[end + len(b"end_header\n"):]
    if len(body) != n_vert * 12 + n_face * _FACE_DTYPE.itemsize:
        return None
    vertices = np.frombuffer(body, dtype="<f4", count=n_vert * 3).reshape(n_vert, 3)
    faces = np.frombuffer(body, dtype=_FACE_DTYPE, count=n_face, offset=n_vert * 12)
    if n_face and not np.all(faces["n"] == 3):
        return None
    return vertices.astype(np.float32), faces["v"].astype(np.int32)


def read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read (vertices float32 (V,3), triangles int32 (T,3)) from .ply/.obj/... keeping face order."""
    path = Path(path)
    if path.suffix.lower() == ".ply":
        own = _read_own_ply(path)
        if own is not None:
            return own
    import trimesh

    mesh = trimesh.load(str(path), force="mesh", process=False, maintain_order=True)
    vertices = np.asarray(mesh.vertices, dtype=np.float32)
    triangles = np.asarray(mesh.faces, dtype=np.int32)
    return vertices, triangles
