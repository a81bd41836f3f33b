"""Apartment floor layouts: BSP rooms in a rectangular or L-shaped footprint, doors, windows.

The layout is pure 2-D bookkeeping (rectangles and wall segments); `architecture` turns it
into meshes.  Rooms come from recursively splitting the footprint (a binary space
partition); every split wall receives one doorway between the two sides, which connects
the BSP tree and therefore every room with every other one.  Optional extra doors add
loops.  Interior walls are centred on split lines; the L-shape's notch line is a thick
wall so that all rooms stay rectangles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .architecture import Opening, Rect, WallSegment

SIDES = ("left", "right", "bottom", "top")


@dataclass
class Cell:
    """A BSP leaf or node: boundary rectangle plus, per side, how far the wall face is inward
    (`shrink`) and how far the wall extends outward past the boundary (`out`)."""

    x0: float
    y0: float
    x1: float
    y1: float
    shrink: dict[str, float]
    out: dict[str, float]

    def interior(self) -> Rect:
        s = self.shrink
        return (self.x0 + s["left"], self.y0 + s["bottom"], self.x1 - s["right"], self.y1 - s["top"])

    def scaled(self, factor: float) -> Cell:
        return Cell(self.x0 * factor, self.y0 * factor, self.x1 * factor, self.y1 * factor,
                    dict(self.shrink), dict(self.out))

    def wall_middle(self, side: str) -> float:
        """Coordinate of the middle of the wall on `side` (where a perpendicular split wall ends)."""
        inward = 0.5 * (self.shrink[side] - self.out[side])
        return {"left": self.x0 + inward, "right": self.x1 - inward,
                "bottom": self.y0 + inward, "top": self.y1 - inward}[side]


@dataclass
class Split:
    """A BSP split line: wall along `axis` at `coord`, spanning the parent's extent."""

    axis: str  # the wall runs along this axis
    coord: float
    lo: float
    hi: float
    across_lo: float  # offsets of the wall faces relative to coord
    across_hi: float

    def scaled(self, factor: float, parent_lo_mid: float, parent_hi_mid: float) -> Split:
        return Split(self.axis, self.coord * factor, parent_lo_mid, parent_hi_mid, self.across_lo, self.across_hi)


@dataclass
class Layout:
    """A complete 2-D apartment layout in metres."""

    width: float
    depth: float
    notch: tuple[float, float] | None  # (notch width, notch depth) cut from the top-right corner
    leaves: list[Cell]
    splits: list[tuple[Split, Cell]]  # split and the parent cell it divided
    exterior: list[WallSegment]
    doors: list[tuple[int, Opening, int, int]] = field(default_factory=list)  # (split idx, opening, leaf a, leaf b)
    windows: list[tuple[int, Opening]] = field(default_factory=list)  # (exterior wall idx, opening)

    def footprint(self) -> list[Rect]:
        if self.notch is None:
            return [(0.0, 0.0, self.width, self.depth)]
        nw, nh = self.notch
        return [(0.0, 0.0, self.width, self.depth - nh), (0.0, self.depth - nh, self.width - nw, self.depth)]

    def outline(self) -> np.ndarray:
        w, h = self.width, self.depth
        if self.notch is None:
            return np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=np.float64)
        nw, nh = self.notch
        return np.array([[0, 0], [w, 0], [w, h - nh], [w - nw, h - nh], [w - nw, h], [0, h]], dtype=np.float64)

    def split_wall(self, index: int) -> WallSegment:
        split, _ = self.splits[index]
        openings = tuple(sorted((op for s, op, _, _ in self.doors if s == index), key=lambda o: o.lo))
        return WallSegment(split.axis, split.lo, split.hi, split.coord + split.across_lo,
                           split.coord + split.across_hi, 0, openings)

    def walls(self) -> list[WallSegment]:
        out = [self.split_wall(i) for i in range(len(self.splits))]
        for i, wall in enumerate(self.exterior):
            openings = tuple(sorted((op for w, op in self.windows if w == i), key=lambda o: o.lo))
            out.append(WallSegment(wall.axis, wall.lo, wall.hi, wall.across_lo, wall.across_hi,
                                   wall.exterior, openings))
        return out

    def door_rects(self) -> list[Rect]:
        """Floor rectangles of the doorway gaps (wall thickness x door width)."""
        rects = []
        for s, op, _, _ in self.doors:
            split = self.splits[s][0]
            c0, c1 = split.coord + split.across_lo, split.coord + split.across_hi
            rects.append((op.lo, c0, op.hi, c1) if split.axis == "x" else (c0, op.lo, c1, op.hi))
        return rects

    def door_clearance_zones(self, depth: float, margin: float = 0.1) -> list[Rect]:
        """Rectangles in front of every doorway (both sides) that furniture must keep free."""
        zones = []
        for s, op, _, _ in self.doors:
            split = self.splits[s][0]
            c0, c1 = split.coord + split.across_lo - depth, split.coord + split.across_hi + depth
            a0, a1 = op.lo - margin, op.hi + margin
            zones.append((a0, c0, a1, c1) if split.axis == "x" else (c0, a0, c1, a1))
        return zones

    def interior_area(self) -> float:
        rooms = sum((r[2] - r[0]) * (r[3] - r[1]) for r in (c.interior() for c in self.leaves))
        doors = sum((r[2] - r[0]) * (r[3] - r[1]) for r in self.door_rects())
        return float(rooms + doors)


def _root_cells(width: float, depth: float, notch: tuple[float, float] | None, te: float) -> tuple[list[Cell], list[tuple[Split, Cell]]]:
    ext = {s: te for s in SIDES}
    zero = {s: 0.0 for s in SIDES}
    if notch is None:
        return [Cell(0.0, 0.0, width, depth, dict(ext), dict(zero))], []
    nw, nh = notch
    y = depth - nh
    a = Cell(0.0, 0.0, width, y, dict(ext), dict(zero))
    b = Cell(0.0, y, width - nw, depth, {**ext, "bottom": 0.0}, {**zero, "bottom": te})
    parent = Cell(0.0, 0.0, width - nw, depth, {**ext, "right": 0.0}, dict(zero))  # notch wall runs to x = w - nw
    return [a, b], [(Split("x", y, 0.0, width - nw, -te, 0.0), parent)]


def _exterior_walls(width: float, depth: float, notch: tuple[float, float] | None, te: float) -> list[WallSegment]:
    w, h = width, depth
    if notch is None:
        return [WallSegment("x", 0.0, w, 0.0, te, -1), WallSegment("x", 0.0, w, h - te, h, +1),
                WallSegment("y", 0.0, h, 0.0, te, -1), WallSegment("y", 0.0, h, w - te, w, +1)]
    nw, nh = notch
    return [WallSegment("x", 0.0, w, 0.0, te, -1), WallSegment("y", 0.0, h, 0.0, te, -1),
            WallSegment("y", 0.0, h - nh, w - te, w, +1), WallSegment("x", w - nw, w, h - nh - te, h - nh, +1),
            WallSegment("y", h - nh, h, w - nw - te, w - nw, +1), WallSegment("x", 0.0, w - nw, h - te, h, +1)]


def bsp_split(
    width: float, depth: float, notch: tuple[float, float] | None, rooms: int, rng: np.random.Generator,
    te: float, ti: float, min_side: float,
) -> Layout | None:
    """Split the footprint into `rooms` rectangles (None if the footprint cannot hold them)."""
    leaves, splits = _root_cells(width, depth, notch, te)
    while len(leaves) < rooms:
        sizes = np.array([[c.x1 - c.x0, c.y1 - c.y0] for c in leaves])
        splittable = sizes.max(axis=1) >= 2.0 * min_side
        if not np.any(splittable):
            return None
        weight = np.where(splittable, (sizes[:, 0] * sizes[:, 1]) ** 2, 0.0)
        k = int(rng.choice(len(leaves), p=weight / weight.sum()))
        cell = leaves.pop(k)
        w, h = sizes[k]
        vertical = w > h if abs(w - h) > 0.15 * max(w, h) or min(w, h) < 2.0 * min_side else bool(rng.random() < 0.5)
        length = w if vertical else h
        frac_lo, frac_hi = max(0.35, min_side / length), min(0.65, 1.0 - min_side / length)
        cut = float(rng.uniform(frac_lo, frac_hi)) if frac_hi > frac_lo else 0.5
        if vertical:
            c = cell.x0 + cut * w
            first = Cell(cell.x0, cell.y0, c, cell.y1, {**cell.shrink, "right": ti / 2}, {**cell.out, "right": ti / 2})
            second = Cell(c, cell.y0, cell.x1, cell.y1, {**cell.shrink, "left": ti / 2}, {**cell.out, "left": ti / 2})
            splits.append((Split("y", c, 0.0, 0.0, -ti / 2, ti / 2), cell))
        else:
            c = cell.y0 + cut * h
            first = Cell(cell.x0, cell.y0, cell.x1, c, {**cell.shrink, "top": ti / 2}, {**cell.out, "top": ti / 2})
            second = Cell(cell.x0, c, cell.x1, cell.y1, {**cell.shrink, "bottom": ti / 2}, {**cell.out, "bottom": ti / 2})
            splits.append((Split("x", c, 0.0, 0.0, -ti / 2, ti / 2), cell))
        leaves.extend([first, second])
    layout = Layout(width, depth, notch, leaves, [], _exterior_walls(width, depth, notch, te))
    layout.splits = [(_extent(s, parent), parent) for s, parent in splits]
    return layout


def _extent(split: Split, parent: Cell) -> Split:
    """Give a split wall its extent: between the middles of the parent's perpendicular walls."""
    if split.axis == "y":
        lo, hi = parent.wall_middle("bottom"), parent.wall_middle("top")
    else:
        lo, hi = parent.wall_middle("left"), parent.wall_middle("right")
    return Split(split.axis, split.coord, lo, hi, split.across_lo, split.across_hi)


def scale_layout(layout: Layout, factor: float) -> Layout:
    """Scale all boundaries (not wall thicknesses) by `factor`; doors/windows must be re-placed."""
    notch = None if layout.notch is None else (layout.notch[0] * factor, layout.notch[1] * factor)
    te = layout.exterior[0].thickness
    out = Layout(layout.width * factor, layout.depth * factor, notch, [c.scaled(factor) for c in layout.leaves],
                 [], _exterior_walls(layout.width * factor, layout.depth * factor, notch, te))
    for split, parent in layout.splits:
        p = parent.scaled(factor)
        scaled = Split(split.axis, split.coord * factor, 0.0, 0.0, split.across_lo, split.across_hi)
        out.splits.append((_extent(scaled, p), p))
    return out


def _along_interior(cell: Cell, axis: str) -> tuple[float, float]:
    x0, y0, x1, y1 = cell.interior()
    return (x0, x1) if axis == "x" else (y0, y1)


def _touching(layout: Layout, split: Split) -> tuple[list[int], list[int]]:
    """Leaves whose boundary lies on the split line, below/left (a) and above/right (b)."""
    a, b = [], []
    for i, c in enumerate(layout.leaves):
        lo, hi = (c.x0, c.x1) if split.axis == "x" else (c.y0, c.y1)
        if min(hi, split.hi) - max(lo, split.lo) <= 0.0:
            continue
        near, far = (c.y1, c.y0) if split.axis == "x" else (c.x1, c.x0)
        if abs(near - split.coord) < 1e-6:
            a.append(i)
        elif abs(far - split.coord) < 1e-6:
            b.append(i)
    return a, b


def place_doors(
    layout: Layout, rng: np.random.Generator, width_range: tuple[float, float], loop_probability: float,
    margin: float = 0.25,
) -> bool:
    """One doorway per split wall (connecting both sides), plus optional loop doors. False if impossible."""
    layout.doors = []
    for s, (split, _) in enumerate(layout.splits):
        a_ids, b_ids = _touching(layout, split)
        options = []
        for i in a_ids:
            ia = _along_interior(layout.leaves[i], split.axis)
            for j in b_ids:
                ib = _along_interior(layout.leaves[j], split.axis)
                lo, hi = max(ia[0], ib[0], split.lo) + margin, min(ia[1], ib[1], split.hi) - margin
                if hi - lo >= width_range[1]:
                    options.append((i, j, lo, hi))
        if not options:
            return False
        order = rng.permutation(len(options))
        n_doors = 2 if (len(options) > 1 and rng.random() < loop_probability) else 1
        for k in order[:n_doors]:
            i, j, lo, hi = options[int(k)]
            w = float(rng.uniform(*width_range))
            start = float(rng.uniform(lo, hi - w))
            layout.doors.append((s, Opening(start, start + w, "door"), i, j))
    return True


def place_windows(layout: Layout, rng: np.random.Generator, probability: float, margin: float = 0.4) -> None:
    """Sealed windows on exterior walls, at most one per room and wall, inside the room's span."""
    layout.windows = []
    for w_idx, wall in enumerate(layout.exterior):
        face = wall.across_hi if wall.exterior < 0 else wall.across_lo
        spans = []
        for cell in layout.leaves:
            x0, y0, x1, y1 = cell.interior()
            faces = (y0, y1) if wall.axis == "x" else (x0, x1)
            if min(abs(faces[0] - face), abs(faces[1] - face)) > 1e-6:
                continue
            lo, hi = (x0, x1) if wall.axis == "x" else (y0, y1)
            lo, hi = max(lo, wall.lo) + margin, min(hi, wall.hi) - margin
            if hi - lo >= 1.0:
                spans.append((lo, hi))
        for lo, hi in sorted(spans):
            if rng.random() >= probability:
                continue
            width = float(min(rng.uniform(1.0, 1.8), hi - lo))
            start = float(rng.uniform(lo, hi - width))
            layout.windows.append((w_idx, Opening(start, start + width, "window")))
