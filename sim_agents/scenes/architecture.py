"""Building structure meshes: thick walls with doorways and sealed windows, floor and ceiling slabs.

Walls are closed boxes with real thickness so that sensors see two faces and the free
space grid sees solid volume.  Windows are sealed the way the paper seals them: the
exterior face stays closed by a thin panel flush with the outside, leaving a recess
inside.  Floor and ceiling slabs only expose the interior (rooms and doorways) on their
inner face, which makes the floor-class area equal to the interior floor area.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .model import CLASS_CEILING, CLASS_FLOOR, CLASS_WALL, STRUCTURE_INSTANCE
from .primitives import MeshBuilder, box, rect_face, vertical_quad

Rect = tuple[float, float, float, float]
"""(x_min, y_min, x_max, y_max)."""

DOOR_HEIGHT = 2.05
WINDOW_SILL = 0.9
WINDOW_TOP = 2.2
WINDOW_PANEL = 0.04
SLAB_THICKNESS = 0.1


@dataclass(frozen=True)
class Opening:
    """A doorway (open gap with lintel) or a sealed window along a wall, [lo, hi] along its axis."""

    lo: float
    hi: float
    kind: str

    def __post_init__(self) -> None:
        if self.kind not in ("door", "window"):
            raise ValueError(f"opening kind must be 'door' or 'window', got {self.kind!r}")
        if not self.hi > self.lo:
            raise ValueError("opening needs hi > lo")


@dataclass(frozen=True)
class WallSegment:
    """A straight wall box running along `axis` ('x' or 'y').

    `lo..hi` is the extent along the axis, `across_lo..across_hi` the thickness span on the
    other axis.  `exterior` is +1 / -1 when the outside is on the across_hi / across_lo side
    (windows get their panel there) and 0 for interior walls.
    """

    axis: str
    lo: float
    hi: float
    across_lo: float
    across_hi: float
    exterior: int = 0
    openings: tuple[Opening, ...] = ()

    def __post_init__(self) -> None:
        if self.axis not in ("x", "y"):
            raise ValueError("axis must be 'x' or 'y'")
        if not (self.hi > self.lo and self.across_hi > self.across_lo):
            raise ValueError(f"degenerate wall {self}")
        if self.exterior not in (-1, 0, 1):
            raise ValueError("exterior must be -1, 0 or +1")
        spans = sorted((o.lo, o.hi) for o in self.openings)
        for (_, a1), (b0, _) in zip(spans, spans[1:], strict=False):
            if b0 < a1:
                raise ValueError("wall openings overlap")
        if spans and (spans[0][0] < self.lo or spans[-1][1] > self.hi):
            raise ValueError("opening outside its wall")

    @property
    def thickness(self) -> float:
        return self.across_hi - self.across_lo

    def boxes(self, height: float) -> list[tuple[Rect, float, float]]:
        """Solid pieces as ((x0, y0, x1, y1), z0, z1), openings cut out."""
        pieces: list[tuple[float, float, float, float, float, float]] = []  # along lo, hi, across lo, hi, z0, z1
        a_lo, a_hi = self.across_lo, self.across_hi
        cursor = self.lo
        for op in sorted(self.openings, key=lambda o: o.lo):
            if op.lo > cursor + 1e-9:
                pieces.append((cursor, op.lo, a_lo, a_hi, 0.0, height))
            if op.kind == "door":
                pieces.append((op.lo, op.hi, a_lo, a_hi, DOOR_HEIGHT, height))
            else:
                pieces.append((op.lo, op.hi, a_lo, a_hi, 0.0, WINDOW_SILL))
                pieces.append((op.lo, op.hi, a_lo, a_hi, WINDOW_TOP, height))
                if self.exterior > 0:
                    pieces.append((op.lo, op.hi, a_hi - WINDOW_PANEL, a_hi, WINDOW_SILL, WINDOW_TOP))
                else:
                    pieces.append((op.lo, op.hi, a_lo, a_lo + WINDOW_PANEL, WINDOW_SILL, WINDOW_TOP))
            cursor = op.hi
        if self.hi > cursor + 1e-9:
            pieces.append((cursor, self.hi, a_lo, a_hi, 0.0, height))
        out = []
        for l0, l1, c0, c1, z0, z1 in pieces:
            rect = (l0, c0, l1, c1) if self.axis == "x" else (c0, l0, c1, l1)
            out.append((rect, z0, z1))
        return out


def build_structure(
    builder: MeshBuilder,
    walls: Sequence[WallSegment],
    footprint: Sequence[Rect],
    outline: np.ndarray,
    floor_rects: Sequence[Rect],
    ceiling_rects: Sequence[Rect],
    height: float,
) -> None:
    """Add walls, the floor slab (exposing `floor_rects`) and the ceiling slab to `builder`.

    `footprint` rectangles tile the building's outer footprint and `outline` is its outer
    boundary polygon (counter-clockwise), used for the slabs' undersides and edges.
    """
    for wall in walls:
        for (x0, y0, x1, y1), z0, z1 in wall.boxes(height):
            builder.add(box((x0, y0, z0), (x1, y1, z1)), STRUCTURE_INSTANCE, CLASS_WALL)
    for x0, y0, x1, y1 in floor_rects:
        builder.add(rect_face(x0, y0, x1, y1, 0.0, up=True), STRUCTURE_INSTANCE, CLASS_FLOOR)
    for x0, y0, x1, y1 in ceiling_rects:
        builder.add(rect_face(x0, y0, x1, y1, height, up=False), STRUCTURE_INSTANCE, CLASS_CEILING)
    for x0, y0, x1, y1 in footprint:
        builder.add(rect_face(x0, y0, x1, y1, -SLAB_THICKNESS, up=False), STRUCTURE_INSTANCE, CLASS_FLOOR)
        builder.add(rect_face(x0, y0, x1, y1, height + SLAB_THICKNESS, up=True), STRUCTURE_INSTANCE, CLASS_CEILING)
    outline = np.asarray(outline, dtype=np.float64)
    for k in range(len(outline)):
        p, q = outline[k], outline[(k + 1) % len(outline)]
        d = q - p
        outward = np.array([d[1], -d[0]])
        builder.add(vertical_quad(p, q, -SLAB_THICKNESS, 0.0, outward), STRUCTURE_INSTANCE, CLASS_FLOOR)
        builder.add(vertical_quad(p, q, height, height + SLAB_THICKNESS, outward), STRUCTURE_INSTANCE, CLASS_CEILING)


def wall_footprints(walls: Sequence[WallSegment], height: float, below: float) -> list[Rect]:
    """2-D rectangles of wall pieces that reach below `below` (e.g. robot height); for rasters."""
    return [rect for wall in walls for rect, z0, _ in wall.boxes(height) if z0 < below]
