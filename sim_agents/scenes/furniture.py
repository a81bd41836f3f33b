"""Furniture built from boxes, cylinders and blobs, with concavities and self-occlusion.

Autoscanning is only interesting when objects hide parts of themselves (under a table,
inside a shelf compartment, behind a sofa arm), so every builder leaves such spaces.
All builders work in the object's local frame: centred on the origin in x/y, standing on
z = 0, width along x, depth along y, *front facing +y* (backrests, headboards, shelf
backs sit at -y).  `FURNITURE_DIMENSIONS` holds the size ranges used by the generator.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .primitives import Part, box, cylinder, ellipsoid, rotation_z

DimRange = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]

FURNITURE_DIMENSIONS: dict[str, DimRange] = {
    # category: ((w_min, w_max), (d_min, d_max), (h_min, h_max))
    "table": ((1.2, 1.8), (0.75, 1.0), (0.72, 0.78)),
    "coffee_table": ((0.8, 1.2), (0.5, 0.7), (0.4, 0.48)),
    "chair": ((0.42, 0.5), (0.42, 0.5), (0.85, 1.0)),
    "sofa": ((1.6, 2.3), (0.8, 0.95), (0.78, 0.9)),
    "bed": ((1.0, 1.8), (2.0, 2.1), (0.95, 1.15)),
    "shelf": ((0.6, 1.2), (0.3, 0.4), (1.2, 2.0)),
    "desk": ((1.0, 1.6), (0.6, 0.75), (0.72, 0.76)),
    "cabinet": ((0.5, 1.2), (0.4, 0.6), (0.6, 1.9)),
    "nightstand": ((0.4, 0.5), (0.35, 0.45), (0.5, 0.6)),
    "lamp": ((0.35, 0.45), (0.35, 0.45), (1.3, 1.7)),
    "plant": ((0.3, 0.6), (0.3, 0.6), (0.6, 1.5)),
}


def build_table(w: float, d: float, h: float, top: float = 0.04, leg: float = 0.05) -> list[Part]:
    """Table top on four legs (the space below is the concavity)."""
    parts = [box((-w / 2, -d / 2, h - top), (w / 2, d / 2, h))]
    inset = 0.04
    for sx in (-1, 1):
        for sy in (-1, 1):
            cx, cy = sx * (w / 2 - inset - leg / 2), sy * (d / 2 - inset - leg / 2)
            parts.append(box((cx - leg / 2, cy - leg / 2, 0.0), (cx + leg / 2, cy + leg / 2, h - top)))
    return parts


def build_chair(w: float, d: float, h: float, seat_h: float = 0.45) -> list[Part]:
    """Seat on four legs with a backrest at -y (facing +y)."""
    t, leg = 0.04, 0.035
    parts = [box((-w / 2, -d / 2, seat_h - t), (w / 2, d / 2, seat_h))]
    for sx in (-1, 1):
        for sy in (-1, 1):
            cx, cy = sx * (w / 2 - leg / 2), sy * (d / 2 - leg / 2)
            parts.append(box((cx - leg / 2, cy - leg / 2, 0.0), (cx + leg / 2, cy + leg / 2, seat_h - t)))
    parts.append(box((-w / 2, -d / 2, seat_h), (w / 2, -d / 2 + 0.04, h)))
    return parts


def build_sofa(w: float, d: float, h: float) -> list[Part]:
    """Seat base, backrest at -y and two arms: the seat well is occluded from most views."""
    arm, back, seat = 0.16, 0.2, 0.42
    return [
        box((-w / 2 + arm, -d / 2 + back, 0.0), (w / 2 - arm, d / 2, seat)),
        box((-w / 2, -d / 2, 0.0), (w / 2, -d / 2 + back, h)),
        box((-w / 2, -d / 2 + back, 0.0), (-w / 2 + arm, d / 2, 0.62)),
        box((w / 2 - arm, -d / 2 + back, 0.0), (w / 2, d / 2, 0.62)),
        box((-w / 2 + arm, -d / 2 + back, seat), (w / 2 - arm, -d / 2 + back + 0.12, seat + 0.3)),
    ]


def build_bed(w: float, d: float, h: float) -> list[Part]:
    """Frame on legs, mattress, headboard at -y (foot end faces +y)."""
    leg, frame_lo, frame_hi = 0.06, 0.12, 0.32
    parts = [box((-w / 2, -d / 2 + 0.06, frame_lo), (w / 2, d / 2, frame_hi)),
             box((-w / 2 + 0.03, -d / 2 + 0.08, frame_hi), (w / 2 - 0.03, d / 2 - 0.03, frame_hi + 0.2)),
             box((-w / 2, -d / 2, 0.0), (w / 2, -d / 2 + 0.06, h))]
    for sx in (-1, 1):
        cx, cy = sx * (w / 2 - leg / 2), d / 2 - leg / 2
        parts.append(box((cx - leg / 2, cy - leg / 2, 0.0), (cx + leg / 2, cy + leg / 2, frame_lo)))
    return parts


def build_shelf(w: float, d: float, h: float, boards: int = 4, divider: bool = True) -> list[Part]:
    """Open-front bookshelf: sides, back panel at -y, plinth, top and `boards` compartments.

    The compartments are the concavity tests rely on: a horizontal ray entering the open
    front at a compartment's mid-height hits the back panel.
    """
    t, back = 0.02, 0.015
    plinth = 0.08
    parts = [
        box((-w / 2, -d / 2, 0.0), (-w / 2 + t, d / 2, h)),
        box((w / 2 - t, -d / 2, 0.0), (w / 2, d / 2, h)),
        box((-w / 2 + t, -d / 2, 0.0), (w / 2 - t, -d / 2 + back, h)),
        box((-w / 2 + t, -d / 2 + back, 0.0), (w / 2 - t, d / 2, plinth)),
        box((-w / 2 + t, -d / 2 + back, h - t), (w / 2 - t, d / 2, h)),
    ]
    levels = shelf_board_levels(h, boards)
    for z in levels[1:-1]:
        parts.append(box((-w / 2 + t, -d / 2 + back, z - t / 2), (w / 2 - t, d / 2 - 0.01, z + t / 2)))
    if divider and w > 0.8:
        parts.append(box((-t / 2, -d / 2 + back, plinth), (t / 2, d / 2 - 0.01, h - t)))
    return parts


def shelf_board_levels(h: float, boards: int) -> np.ndarray:
    """Heights from the plinth top to the top board delimiting `boards` compartments."""
    return np.linspace(0.08, h - 0.02, boards + 1)


def build_desk(w: float, d: float, h: float) -> list[Part]:
    """Desk top, drawer block on the right (+x) side, two legs on the left."""
    top, leg, block_w = 0.03, 0.05, min(0.42, 0.4 * w)
    parts = [box((-w / 2, -d / 2, h - top), (w / 2, d / 2, h)),
             box((w / 2 - block_w, -d / 2 + 0.02, 0.0), (w / 2 - 0.02, d / 2 - 0.02, h - top))]
    for sy in (-1, 1):
        cx, cy = -w / 2 + 0.03 + leg / 2, sy * (d / 2 - 0.03 - leg / 2)
        parts.append(box((cx - leg / 2, cy - leg / 2, 0.0), (cx + leg / 2, cy + leg / 2, h - top)))
    parts.append(box((-w / 2 + 0.05, -d / 2 + 0.02, h - 0.3), (w / 2 - block_w, -d / 2 + 0.04, h - top)))
    return parts


def build_cabinet(w: float, d: float, h: float, door_angle: float = 0.7) -> list[Part]:
    """Cabinet shell open at the front with one inner board and a door ajar on the left hinge."""
    t = 0.02
    parts = [
        box((-w / 2, -d / 2, 0.0), (-w / 2 + t, d / 2, h)),
        box((w / 2 - t, -d / 2, 0.0), (w / 2, d / 2, h)),
        box((-w / 2 + t, -d / 2, 0.0), (w / 2 - t, -d / 2 + t, h)),
        box((-w / 2 + t, -d / 2 + t, 0.0), (w / 2 - t, d / 2, 0.06)),
        box((-w / 2 + t, -d / 2 + t, h - t), (w / 2 - t, d / 2, h)),
        box((-w / 2 + t, -d / 2 + t, h / 2 - t / 2), (w / 2 - t, d / 2 - 0.02, h / 2 + t / 2)),
    ]
    # right half closed by a door in place, left door swung open by `door_angle` about its hinge
    parts.append(box((0.0, d / 2 - t, 0.06), (w / 2 - t, d / 2, h - t)))
    door_w = w / 2 - t
    door_v, door_t = box((0.0, -t, 0.06), (door_w, 0.0, h - t))
    rot = rotation_z(door_angle)
    door_v = door_v.copy()
    door_v[:, :2] = door_v[:, :2] @ rot.T + np.array([-w / 2, d / 2])
    parts.append((door_v, door_t))
    return parts


def build_lamp(w: float, d: float, h: float) -> list[Part]:
    """Floor lamp: base disc, pole, open-looking frustum shade."""
    r_shade = min(w, d) / 2
    return [
        cylinder((0.0, 0.0), 0.0, 0.03, r_shade * 0.6, segments=16),
        cylinder((0.0, 0.0), 0.03, h - 0.25, 0.015, segments=8),
        cylinder((0.0, 0.0), h - 0.3, h, r_shade, r_shade * 0.6, segments=16),
    ]


def build_plant(w: float, d: float, h: float, rng: np.random.Generator) -> list[Part]:
    """Pot (frustum) plus 2-4 stacked, jittered foliage blobs."""
    r = min(w, d) / 2
    pot_h = float(np.clip(0.3 * h, 0.2, 0.45))
    parts = [cylinder((0.0, 0.0), 0.0, pot_h, 0.6 * r, 0.75 * r, segments=14),
             cylinder((0.0, 0.0), pot_h - 0.02, pot_h + 0.03, 0.2 * r, segments=8)]
    blobs = int(rng.integers(2, 5))
    z = pot_h + 0.03
    span = (h - z) / blobs
    for k in range(blobs):
        radius = r * (1.0 - 0.2 * k / blobs) * float(rng.uniform(0.75, 1.0))
        jx, jy = rng.uniform(-0.2, 0.2, size=2) * r
        rz = span * 0.6
        parts.append(ellipsoid((float(jx), float(jy), z + span * (k + 0.5)), (radius, radius, rz)))
    return parts


def build_furniture(kind: str, w: float, d: float, h: float, rng: np.random.Generator) -> list[Part]:
    """Dispatch by kind (a category or a variant such as 'coffee_table' / 'nightstand')."""
    simple: dict[str, Callable[[float, float, float], list[Part]]] = {
        "table": build_table, "coffee_table": build_table, "chair": build_chair, "sofa": build_sofa,
        "bed": build_bed, "desk": build_desk, "lamp": build_lamp,
    }
    if kind in simple:
        return simple[kind](w, d, h)
    if kind == "shelf":
        return build_shelf(w, d, h, boards=int(rng.integers(3, 6)), divider=bool(rng.random() < 0.6))
    if kind in ("cabinet", "nightstand"):
        return build_cabinet(w, d, h, door_angle=float(rng.uniform(0.4, 1.2)))
    if kind == "plant":
        return build_plant(w, d, h, rng)
    raise ValueError(f"unknown furniture kind {kind!r}")


CATEGORY_OF_KIND = {"coffee_table": "table", "nightstand": "cabinet"}


def category_of(kind: str) -> str:
    """Scene category for a furniture kind (variants map to their category)."""
    return CATEGORY_OF_KIND.get(kind, kind)
