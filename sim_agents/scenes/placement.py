"""Furniture placement per room type, without overlaps, blocked doorways or cut-off floor.

Placement works on a 2-D blocked raster (walls + placed footprints) so every tentative
object can be checked in about a millisecond: the room's floor, eroded by the robot
radius, must stay one component that reaches all of the room's doorways, with no
sizeable unreachable pocket.  The generator re-checks the final mesh with the real
ground-truth grid afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .architecture import Rect
from .furniture import FURNITURE_DIMENSIONS, build_furniture
from .ground_truth import robot_clearance
from .primitives import Part, rotation_z, transform_part

# room kind -> list of (furniture kind, mode, min count, max count); modes documented in `place_room`
RECIPES: dict[str, list[tuple[str, str, int, int]]] = {
    "living": [("sofa", "wall", 1, 1), ("coffee_table", "front", 1, 1), ("shelf", "wall", 1, 2),
               ("plant", "corner", 1, 2), ("lamp", "corner", 1, 1), ("chair", "wall", 0, 2), ("cabinet", "wall", 0, 1)],
    "kitchen": [("cabinet", "wall", 2, 3), ("table", "center", 1, 1), ("chair", "around", 2, 4),
                ("plant", "corner", 0, 1), ("shelf", "wall", 0, 1)],
    "dining": [("table", "center", 1, 1), ("chair", "around", 4, 6), ("cabinet", "wall", 1, 2), ("plant", "corner", 1, 1)],
    "bedroom": [("bed", "wall_middle", 1, 1), ("nightstand", "beside", 1, 2), ("cabinet", "wall", 1, 1),
                ("lamp", "corner", 0, 1), ("plant", "corner", 0, 1), ("shelf", "wall", 0, 1)],
    "office": [("desk", "wall", 1, 1), ("chair", "front", 1, 1), ("shelf", "wall", 1, 2), ("cabinet", "wall", 0, 1),
               ("plant", "corner", 0, 1), ("lamp", "corner", 0, 1)],
    "bath": [("cabinet", "wall", 1, 1), ("plant", "corner", 0, 1)],
}

WALL_GAP = 0.03
SPACING = 0.05
_YAW_OF_SIDE = {"bottom": 0.0, "right": np.pi / 2, "top": np.pi, "left": -np.pi / 2}


@dataclass
class Placed:
    """A placed furniture piece: world-frame parts and its 2-D footprint."""

    kind: str
    room_index: int
    center: tuple[float, float]
    yaw: float
    side: str | None
    parts: list[Part]
    rect: Rect


class BlockedRaster:
    """2-D raster of cells a robot cannot enter (walls, outside, furniture footprints)."""

    def __init__(self, origin: np.ndarray, shape: tuple[int, int], resolution: float) -> None:
        self.origin = np.asarray(origin, dtype=np.float64)
        self.resolution = resolution
        self.blocked = np.zeros(shape, dtype=bool)

    def slices(self, rect: Rect) -> tuple[slice, slice]:
        x0, y0, x1, y1 = rect
        r = self.resolution
        ix0 = max(int(np.floor((x0 - self.origin[0]) / r)), 0)
        iy0 = max(int(np.floor((y0 - self.origin[1]) / r)), 0)
        ix1 = min(int(np.ceil((x1 - self.origin[0]) / r)), self.blocked.shape[1])
        iy1 = min(int(np.ceil((y1 - self.origin[1]) / r)), self.blocked.shape[0])
        return slice(iy0, max(iy1, iy0)), slice(ix0, max(ix1, ix0))

    def mark(self, rect: Rect, value: bool = True) -> None:
        self.blocked[self.slices(rect)] = value

    def room_connected(self, room: Rect, portals: np.ndarray, robot_radius: float, pocket_m2: float = 0.3,
                       extra: Rect | None = None) -> bool:
        """Whether the room's robot-free floor is one component reaching every portal point.

        `extra` is a tentative footprint treated as blocked; portals are (P,2) points just
        inside the room's doorways.
        """
        margin = 0.35
        sy, sx = self.slices((room[0] - margin, room[1] - margin, room[2] + margin, room[3] + margin))
        blocked = self.blocked[sy, sx].copy()
        if extra is not None:
            ey, ex = self.slices(extra)
            blocked[max(ey.start - sy.start, 0):max(ey.stop - sy.start, 0),
                    max(ex.start - sx.start, 0):max(ex.stop - sx.start, 0)] = True
        clear = robot_clearance(~blocked, self.resolution) >= robot_radius
        labels, _ = ndimage.label(clear)
        r = self.resolution
        cx = self.origin[0] + (np.arange(sx.start, sx.stop) + 0.5) * r
        cy = self.origin[1] + (np.arange(sy.start, sy.stop) + 0.5) * r
        inside = ((cy >= room[1]) & (cy < room[3]))[:, None] & ((cx >= room[0]) & (cx < room[2]))[None, :]
        if len(portals):
            pix = np.floor((portals[:, 0] - self.origin[0]) / r).astype(int) - sx.start
            piy = np.floor((portals[:, 1] - self.origin[1]) / r).astype(int) - sy.start
            ok = (pix >= 0) & (pix < labels.shape[1]) & (piy >= 0) & (piy < labels.shape[0])
            if not np.all(ok):
                return False
            ids = labels[piy, pix]
            if np.any(ids == 0) or np.any(ids != ids[0]):
                return False
            main = ids[0]
        else:
            sizes = np.bincount(labels[inside].ravel(), minlength=2)
            sizes[0] = 0
            main = int(np.argmax(sizes))
            if main == 0:
                return False
        pocket = clear & inside & (labels != main)
        return float(pocket.sum()) * r * r < pocket_m2


def _overlaps(rect: Rect, rects: np.ndarray, pad: float) -> bool:
    if len(rects) == 0:
        return False
    return bool(np.any((rect[0] < rects[:, 2] + pad) & (rect[2] + pad > rects[:, 0])
                       & (rect[1] < rects[:, 3] + pad) & (rect[3] + pad > rects[:, 1])))


def _local_extent(parts: list[Part]) -> np.ndarray:
    xy = np.vstack([p[0][:, :2] for p in parts])
    return np.concatenate([xy.min(axis=0), xy.max(axis=0)])  # lx0, ly0, lx1, ly1


def _rotated_extent(ext: np.ndarray, yaw: float) -> np.ndarray:
    corners = np.array([[ext[0], ext[1]], [ext[2], ext[1]], [ext[2], ext[3]], [ext[0], ext[3]]]) @ rotation_z(yaw).T
    return np.concatenate([corners.min(axis=0), corners.max(axis=0)])


@dataclass
class RoomContext:
    """What placement needs to know about one room."""

    index: int
    interior: Rect
    portals: np.ndarray  # (P,2) points just inside its doorways


class FurniturePlacer:
    """Places recipes room by room; keeps all placed footprints and the blocked raster."""

    def __init__(self, raster: BlockedRaster, zones: list[Rect], rng: np.random.Generator, robot_radius: float,
                 attempts: int = 40, max_connectivity_checks: int = 4) -> None:
        self.raster = raster
        self.zones = np.array(zones, dtype=np.float64).reshape(-1, 4)
        self.rng = rng
        self.robot_radius = robot_radius
        self.attempts = attempts
        self.max_checks = max_connectivity_checks
        self.placed: list[Placed] = []

    def _rects(self) -> np.ndarray:
        return np.array([p.rect for p in self.placed], dtype=np.float64).reshape(-1, 4)

    def _fits(self, rect: Rect, room: RoomContext) -> bool:
        x0, y0, x1, y1 = room.interior
        if rect[0] < x0 - 1e-9 or rect[1] < y0 - 1e-9 or rect[2] > x1 + 1e-9 or rect[3] > y1 + 1e-9:
            return False
        return not _overlaps(rect, self.zones, 0.0) and not _overlaps(rect, self._rects(), SPACING)

    def _sample_dims(self, kind: str, room: RoomContext) -> tuple[float, float, float]:
        (w0, w1), (d0, d1), (h0, h1) = FURNITURE_DIMENSIONS[kind]
        x0, y0, x1, y1 = room.interior
        scale = min(1.0, 0.45 * min(x1 - x0, y1 - y0) / max(w1, d1)) if kind in ("table", "bed", "sofa") else 1.0
        w = float(self.rng.uniform(w0, w1)) * max(scale, w0 / w1)
        return w, float(self.rng.uniform(d0, d1)), float(self.rng.uniform(h0, h1))

    def _candidates(self, mode: str, ext: np.ndarray, room: RoomContext, anchor: Placed | None, index: int):
        """Yield (center, yaw, side) candidates for a placement mode."""
        x0, y0, x1, y1 = room.interior
        rng = self.rng
        if mode in ("wall", "corner", "wall_middle"):
            for _ in range(self.attempts):
                side = str(rng.choice(list(_YAW_OF_SIDE)))
                yaw = _YAW_OF_SIDE[side]
                e = _rotated_extent(ext, yaw)
                if side in ("bottom", "top"):
                    lo, hi = x0 + WALL_GAP - e[0], x1 - WALL_GAP - e[2]
                    cy = y0 + WALL_GAP - e[1] if side == "bottom" else y1 - WALL_GAP - e[3]
                else:
                    lo, hi = y0 + WALL_GAP - e[1], y1 - WALL_GAP - e[3]
                    cx = x1 - WALL_GAP - e[2] if side == "right" else x0 + WALL_GAP - e[0]
                if hi < lo:
                    continue
                if mode == "corner":
                    t = lo if rng.random() < 0.5 else hi
                elif mode == "wall_middle":
                    t = float(rng.uniform(0.5 * (lo + hi) - 0.15 * (hi - lo), 0.5 * (lo + hi) + 0.15 * (hi - lo)))
                else:
                    t = float(rng.uniform(lo, hi))
                yield ((t, cy) if side in ("bottom", "top") else (cx, t)), yaw, side
        elif mode == "center":
            for _ in range(self.attempts):
                yaw = 0.0 if (x1 - x0) >= (y1 - y0) else np.pi / 2
                if rng.random() < 0.3:
                    yaw += np.pi / 2
                e = _rotated_extent(ext, yaw)
                mx = max(0.5 * ((x1 - x0) - (e[2] - e[0])) - 0.9, 0.0)
                my = max(0.5 * ((y1 - y0) - (e[3] - e[1])) - 0.9, 0.0)
                c = 0.5 * np.array([x0 + x1, y0 + y1]) + rng.uniform(-1.0, 1.0, size=2) * [0.5 * mx, 0.5 * my]
                yield (float(c[0]), float(c[1])), float(yaw), None
        elif mode == "front" and anchor is not None:
            fwd = rotation_z(anchor.yaw) @ np.array([0.0, 1.0])
            facing = anchor.yaw + (np.pi if anchor.kind in ("desk",) else 0.0)
            e = _rotated_extent(ext, facing)
            depth_anchor = _half_depth(anchor.rect, fwd)
            depth_self = 0.5 * abs(float(fwd @ [e[2] - e[0], e[3] - e[1]]))
            for gap in (0.45, 0.6, 0.3, 0.8):
                if anchor.kind == "desk":
                    gap = min(gap, 0.15)
                c = np.asarray(anchor.center) + fwd * (depth_anchor + gap + depth_self)
                shift = rng.uniform(-0.1, 0.1)
                side_dir = np.array([fwd[1], -fwd[0]])
                c = c + side_dir * shift
                yield (float(c[0]), float(c[1])), float(facing), None
        elif mode == "around" and anchor is not None:
            ax0, ay0, ax1, ay1 = anchor.rect
            w_long = ax1 - ax0 >= ay1 - ay0
            e0 = _rotated_extent(ext, 0.0)
            half_d = 0.5 * (e0[3] - e0[1])
            slots = []
            length = (ax1 - ax0) if w_long else (ay1 - ay0)
            per_side = max(1, min(3, int(length / 0.6)))
            offsets = (np.arange(per_side) + 0.5) / per_side
            for side_sign in (-1, 1):
                for off in offsets:
                    if w_long:
                        cx = ax0 + off * (ax1 - ax0)
                        cy = (ay0 - 0.08 - half_d) if side_sign < 0 else (ay1 + 0.08 + half_d)
                        slots.append(((cx, cy), 0.0 if side_sign < 0 else np.pi))
                    else:
                        cy = ay0 + off * (ay1 - ay0)
                        cx = (ax0 - 0.08 - half_d) if side_sign < 0 else (ax1 + 0.08 + half_d)
                        slots.append(((cx, cy), -np.pi / 2 if side_sign < 0 else np.pi / 2))
            cy_mid, cx_mid = 0.5 * (ay0 + ay1), 0.5 * (ax0 + ax1)
            if w_long:
                slots += [((ax0 - 0.08 - half_d, cy_mid), -np.pi / 2), ((ax1 + 0.08 + half_d, cy_mid), np.pi / 2)]
            else:
                slots += [((cx_mid, ay0 - 0.08 - half_d), 0.0), ((cx_mid, ay1 + 0.08 + half_d), np.pi)]
            if index < len(slots):
                # interleave sides so few chairs still surround the table
                order = np.argsort([(k % per_side) * 2 + (k // per_side) if k < 2 * per_side else 100 + k
                                    for k in range(len(slots))], kind="stable")
                (cx, cy), yaw = slots[int(order[index])]
                yield (float(cx), float(cy)), float(yaw), None
        elif mode == "beside" and anchor is not None and anchor.side is not None:
            along = rotation_z(anchor.yaw) @ np.array([1.0, 0.0])
            e = _rotated_extent(ext, anchor.yaw)
            half_a = 0.5 * abs(float(along @ [anchor.rect[2] - anchor.rect[0], anchor.rect[3] - anchor.rect[1]]))
            half_s = 0.5 * abs(float(along @ [e[2] - e[0], e[3] - e[1]]))
            back = rotation_z(anchor.yaw) @ np.array([0.0, -1.0])
            for sign in ((1, -1) if index % 2 == 0 else (-1, 1)):
                c = np.asarray(anchor.center) + sign * along * (half_a + 0.08 + half_s)
                # align backs to the same wall
                a_back = _extent_along(anchor.rect, back)
                s_back = _extent_along(_rect_at(e, c), back)
                c = c + back * (a_back - s_back)
                yield (float(c[0]), float(c[1])), float(anchor.yaw), anchor.side

    def place(self, kind: str, mode: str, room: RoomContext, anchor: Placed | None, index: int) -> Placed | None:
        """Try to place one piece; returns it (and blocks its footprint) or None."""
        w, d, h = self._sample_dims(kind, room)
        local = build_furniture(kind, w, d, h, self.rng)
        ext = _local_extent(local)
        checks = 0
        for center, yaw, side in self._candidates(mode, ext, room, anchor, index):
            rect = tuple(float(v) for v in _rect_at(_rotated_extent(ext, yaw), np.asarray(center)))
            if not self._fits(rect, room):
                continue
            checks += 1
            if self.raster.room_connected(room.interior, room.portals, self.robot_radius, extra=rect):
                parts = [transform_part(p, yaw, (center[0], center[1], 0.002)) for p in local]
                placed = Placed(kind, room.index, (float(center[0]), float(center[1])), float(yaw), side, parts, rect)
                self.placed.append(placed)
                self.raster.mark(rect)
                return placed
            if checks >= self.max_checks:
                break
        return None

    def place_room(self, room: RoomContext, room_kind: str, density: float = 1.0) -> list[Placed]:
        """Place a room's recipe.

        Modes: 'wall' back against a random wall, 'corner' at a wall's end, 'wall_middle'
        centred on a wall (beds), 'center' in the open (tables), 'front' in front of the
        previous piece (coffee table before the sofa, chair at the desk), 'around' chairs
        around the previous table, 'beside' next to the previous piece on the same wall.
        """
        out: list[Placed] = []
        anchor: Placed | None = None
        for kind, mode, lo, hi in RECIPES[room_kind]:
            count = int(self.rng.integers(lo, hi + 1))
            count = int(round(count * density)) if count > lo else count
            uses_anchor = mode in ("front", "around", "beside")
            for i in range(count):
                if uses_anchor and anchor is None:
                    break
                piece = self.place(kind, mode, room, anchor, i)
                if piece is not None:
                    out.append(piece)
                    if not uses_anchor:
                        anchor = piece
        return out


def _rect_at(ext: np.ndarray, center: np.ndarray) -> Rect:
    return (float(center[0] + ext[0]), float(center[1] + ext[1]), float(center[0] + ext[2]), float(center[1] + ext[3]))


def _half_depth(rect: Rect, direction: np.ndarray) -> float:
    return 0.5 * abs(float(direction @ [rect[2] - rect[0], rect[3] - rect[1]]))


def _extent_along(rect: Rect, direction: np.ndarray) -> float:
    """Max of the rect's projection on an axis-aligned unit direction."""
    xs, ys = (rect[0], rect[2]), (rect[1], rect[3])
    return max(direction[0] * x + direction[1] * y for x in xs for y in ys)

