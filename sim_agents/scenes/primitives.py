"""Closed convex mesh primitives (boxes, cylinders/frustums, ellipsoids, quads).

Every scene is assembled from these few shapes.  They are closed and consistently
wound (normals point outwards) because the ground-truth grid and the sensors rely
on the winding to tell a surface seen from outside from one seen from inside a solid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Part = tuple[np.ndarray, np.ndarray]
"""A mesh part: (V,3) float64 vertices and (T,3) int64 triangles indexing them."""


def orient_outward(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Flip triangles of a convex solid so their normals point away from its centroid.

    Writing the winding by hand for every face is error prone; for convex shapes the
    centroid test is exact and vectorised.
    """
    centroid = vertices.mean(axis=0)
    tri = vertices[triangles]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    outward = np.einsum("ij,ij->i", normals, tri.mean(axis=1) - centroid) >= 0.0
    fixed = triangles.copy()
    fixed[~outward] = fixed[~outward][:, [0, 2, 1]]
    return fixed


def orient_to_normal(vertices: np.ndarray, triangles: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Flip triangles so that their normals agree with a wanted direction (open surfaces)."""
    tri = vertices[triangles]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ok = normals @ np.asarray(normal, dtype=np.float64) >= 0.0
    fixed = triangles.copy()
    fixed[~ok] = fixed[~ok][:, [0, 2, 1]]
    return fixed


_BOX_CORNERS = np.array([[(i >> 0) & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=np.float64)
_BOX_TRIANGLES = np.array(
    [
        [0, 1, 3], [0, 3, 2],  # z-
        [4, 5, 7], [4, 7, 6],  # z+
        [0, 1, 5], [0, 5, 4],  # y-
        [2, 3, 7], [2, 7, 6],  # y+
        [0, 2, 6], [0, 6, 4],  # x-
        [1, 3, 7], [1, 7, 5],  # x+
    ],
    dtype=np.int64,
)


def box(lo: np.ndarray | tuple[float, float, float], hi: np.ndarray | tuple[float, float, float]) -> Part:
    """Axis-aligned closed box between two corners."""
    lo_a = np.asarray(lo, dtype=np.float64)
    hi_a = np.asarray(hi, dtype=np.float64)
    if np.any(hi_a <= lo_a):
        raise ValueError(f"degenerate box {lo_a} .. {hi_a}")
    vertices = lo_a + _BOX_CORNERS * (hi_a - lo_a)
    return vertices, orient_outward(vertices, _BOX_TRIANGLES)


def cylinder(
    center_xy: tuple[float, float],
    z0: float,
    z1: float,
    radius_bottom: float,
    radius_top: float | None = None,
    segments: int = 16,
) -> Part:
    """Closed vertical cylinder or frustum (different top radius), e.g. pots, poles, shades."""
    r_top = radius_bottom if radius_top is None else radius_top
    angles = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    cx, cy = center_xy
    bottom = np.column_stack([cx + radius_bottom * ring[:, 0], cy + radius_bottom * ring[:, 1], np.full(segments, z0)])
    top = np.column_stack([cx + r_top * ring[:, 0], cy + r_top * ring[:, 1], np.full(segments, z1)])
    vertices = np.vstack([bottom, top, [[cx, cy, z0], [cx, cy, z1]]])
    i = np.arange(segments)
    j = (i + 1) % segments
    side = np.vstack([np.column_stack([i, j, j + segments]), np.column_stack([i, j + segments, i + segments])])
    cap_b = np.column_stack([np.full(segments, 2 * segments), j, i])
    cap_t = np.column_stack([np.full(segments, 2 * segments + 1), i + segments, j + segments])
    triangles = np.vstack([side, cap_b, cap_t]).astype(np.int64)
    return vertices, orient_outward(vertices, triangles)


def ellipsoid(center: tuple[float, float, float], radii: tuple[float, float, float], rings: int = 5, sectors: int = 10) -> Part:
    """Closed low-poly ellipsoid (foliage blobs)."""
    phi = np.linspace(0.0, np.pi, rings + 1)[1:-1]
    theta = np.linspace(0.0, 2.0 * np.pi, sectors, endpoint=False)
    p, t = np.meshgrid(phi, theta, indexing="ij")
    unit = np.stack([np.sin(p) * np.cos(t), np.sin(p) * np.sin(t), np.cos(p)], axis=-1).reshape(-1, 3)
    unit = np.vstack([unit, [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])
    vertices = np.asarray(center, dtype=np.float64) + unit * np.asarray(radii, dtype=np.float64)
    n_ring = rings - 1
    r = np.arange(n_ring - 1)[:, None]
    s = np.arange(sectors)[None, :]
    a = r * sectors + s
    b = r * sectors + (s + 1) % sectors
    c = (r + 1) * sectors + s
    d = (r + 1) * sectors + (s + 1) % sectors
    body = np.vstack([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    north, south = n_ring * sectors, n_ring * sectors + 1
    s1 = np.arange(sectors)
    top = np.column_stack([np.full(sectors, north), s1, (s1 + 1) % sectors])
    last = (n_ring - 1) * sectors
    bottom = np.column_stack([np.full(sectors, south), last + (s1 + 1) % sectors, last + s1])
    triangles = np.vstack([body, top, bottom]).astype(np.int64)
    return vertices, orient_outward(vertices, triangles)


def rect_face(x0: float, y0: float, x1: float, y1: float, z: float, up: bool) -> Part:
    """Horizontal rectangle at height z facing +z (up) or -z (used for slabs' faces)."""
    vertices = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], dtype=np.float64)
    triangles = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    return vertices, orient_to_normal(vertices, triangles, np.array([0.0, 0.0, 1.0 if up else -1.0]))


def vertical_quad(p: np.ndarray, q: np.ndarray, z0: float, z1: float, outward: np.ndarray) -> Part:
    """Vertical rectangle above the 2-D segment p->q, facing the given horizontal direction."""
    vertices = np.array([[p[0], p[1], z0], [q[0], q[1], z0], [q[0], q[1], z1], [p[0], p[1], z1]], dtype=np.float64)
    triangles = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    normal = np.array([outward[0], outward[1], 0.0], dtype=np.float64)
    return vertices, orient_to_normal(vertices, triangles, normal)


def rotation_z(yaw: float) -> np.ndarray:
    """2x2 rotation; exact for multiples of 90 degrees so rotated boxes stay axis aligned."""
    quarter = yaw / (np.pi / 2.0)
    if abs(quarter - round(quarter)) < 1e-9:
        k = int(round(quarter)) % 4
        c, s = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)][k]
    else:
        c, s = float(np.cos(yaw)), float(np.sin(yaw))
    return np.array([[c, -s], [s, c]], dtype=np.float64)


def transform_part(part: Part, yaw: float, translation: tuple[float, float, float]) -> Part:
    """Rotate a part about z and translate it (object local frame -> world)."""
    vertices, triangles = part
    rot = rotation_z(yaw)
    out = vertices.copy()
    out[:, :2] = vertices[:, :2] @ rot.T
    out += np.asarray(translation, dtype=np.float64)
    return out, triangles


@dataclass
class MeshBuilder:
    """Accumulates labelled parts and concatenates them once (no per-part array growth)."""

    vertices: list[np.ndarray] = field(default_factory=list)
    triangles: list[np.ndarray] = field(default_factory=list)
    instances: list[np.ndarray] = field(default_factory=list)
    classes: list[np.ndarray] = field(default_factory=list)
    _count: int = 0

    def add(self, part: Part, instance: int, cls: int) -> None:
        """Append one part with its instance id and structure class."""
        vertices, triangles = part
        self.vertices.append(vertices)
        self.triangles.append(triangles + self._count)
        self.instances.append(np.full(len(triangles), instance, dtype=np.int32))
        self.classes.append(np.full(len(triangles), cls, dtype=np.uint8))
        self._count += len(vertices)

    def build(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return (vertices float32, triangles int32, triangle_instance int32, triangle_class uint8)."""
        if not self.vertices:
            raise ValueError("empty mesh")
        return (
            np.vstack(self.vertices).astype(np.float32),
            np.vstack(self.triangles).astype(np.int32),
            np.concatenate(self.instances),
            np.concatenate(self.classes),
        )
