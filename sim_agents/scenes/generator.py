"""Procedural single-floor apartments with ground truth: `generate_scene(size, seed)`.

Pipeline: footprint (rectangle or L) -> BSP rooms -> rescale so the interior floor area
falls in the size class -> doorways (connect the BSP tree, optional loops) and sealed
windows -> room kinds -> furniture per room (no overlap, doorway clearance, raster
connectivity) -> mesh -> ground-truth grid check (drop objects that cut off floor) ->
start poses in the living room -> area-uniform ground-truth samples.

Everything random comes from one `np.random.Generator` seeded by (seed, attempt), so the
same seed gives byte-identical arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .architecture import build_structure, wall_footprints
from .exposure import sample_exposed_instances
from .furniture import category_of
from .ground_truth import reachable_from, select_start_poses
from .layout import Layout, bsp_split, place_doors, place_windows, scale_layout
from .model import CLASS_OBJECT, Room, Scene, SceneError, SceneObject
from .placement import BlockedRaster, FurniturePlacer, Placed, RoomContext
from .primitives import MeshBuilder


@dataclass(frozen=True)
class SizeClass:
    """Interior floor-area bounds (hard) and aim (sampled target) plus room-count range."""

    area_min: float
    area_max: float
    aim: tuple[float, float]
    rooms: tuple[int, int]

    def __post_init__(self) -> None:
        if not (self.area_min <= self.aim[0] < self.aim[1] <= self.area_max):
            raise ValueError("size class aim must lie inside its bounds")
        if not (2 <= self.rooms[0] <= self.rooms[1]):
            raise ValueError("room range must be >= 2 and ordered")

    def contains(self, area: float) -> bool:
        return self.area_min <= area < self.area_max


SIZE_CLASSES: dict[str, SizeClass] = {
    "small": SizeClass(0.0, 230.0, (120.0, 220.0), (4, 6)),
    "medium": SizeClass(230.0, 300.0, (238.0, 292.0), (6, 8)),
    "large": SizeClass(300.0, float("inf"), (310.0, 420.0), (8, 11)),
    "xlarge": SizeClass(450.0, float("inf"), (480.0, 620.0), (11, 15)),
}
"""``xlarge`` is beyond the paper's classes: a floor for long soaks of big fleets (16 robots explore a
large scene in about 7 simulated minutes)."""

ROOM_KIND_ORDER = ("living", "kitchen", "bedroom", "office", "bedroom", "dining", "bedroom", "office",
                   "living", "bedroom", "office")
SMALL_ROOM_M2 = 9.0


@dataclass(frozen=True)
class GeneratorParams:
    """Tunable generator parameters (metres); validated on construction."""

    wall_height: float = 2.6
    exterior_wall: float = 0.2
    interior_wall: float = 0.12
    door_width: tuple[float, float] = (0.9, 1.1)
    door_clearance: float = 1.0
    min_room_side: float = 2.6
    l_shape_probability: float = 0.5
    loop_probability: float = 0.3
    window_probability: float = 0.7
    furniture_density: float = 0.75
    robot_radius: float = 0.3
    robot_height: float = 1.1
    grid_resolution: float = 0.05
    samples_per_object: int = 10_000
    num_start_poses: int = 8
    start_spacing: float = 1.0
    max_attempts: int = 30

    def __post_init__(self) -> None:
        if not 2.2 <= self.wall_height <= 5.0:
            raise ValueError("wall_height must be within 2.2..5 m")
        if not (0.05 <= self.interior_wall <= 0.4 and 0.05 <= self.exterior_wall <= 0.5):
            raise ValueError("wall thicknesses must be 0.05..0.4 (interior) / 0.5 (exterior) m")
        if not (0.9 <= self.door_width[0] <= self.door_width[1] <= 2.0):
            raise ValueError("door_width must be an ordered range within 0.9..2.0 m")
        if self.door_width[0] < 2.0 * self.robot_radius + 0.2:
            raise ValueError("doors must be wider than the robot with margin")
        if self.min_room_side < 2.0:
            raise ValueError("min_room_side must be >= 2 m")
        for name in ("l_shape_probability", "loop_probability", "window_probability"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be a probability")
        if not 0.0 <= self.furniture_density <= 2.0:
            raise ValueError("furniture_density must be within 0..2")
        if self.robot_radius <= 0 or not 0.2 < self.robot_height < self.wall_height:
            raise ValueError("robot must have positive radius and fit under the ceiling")
        if not 0.01 <= self.grid_resolution <= 0.2:
            raise ValueError("grid_resolution must be within 0.01..0.2 m")
        if self.samples_per_object < 1 or self.num_start_poses < 1 or self.max_attempts < 1:
            raise ValueError("samples_per_object, num_start_poses and max_attempts must be >= 1")
        if self.start_spacing < 2.0 * self.robot_radius:
            raise ValueError("start_spacing must keep robots apart")


def _area_at(layout: Layout, factor: float) -> float:
    return scale_layout(layout, factor).interior_area()


def _make_layout(size: SizeClass, params: GeneratorParams, rng: np.random.Generator) -> Layout | None:
    target = float(rng.uniform(*size.aim))
    rooms = int(rng.integers(size.rooms[0], size.rooms[1] + 1))
    aspect = float(rng.uniform(1.0, 1.6))
    notch = None
    gross = target * 1.12
    if rng.random() < params.l_shape_probability:
        fw, fh = float(rng.uniform(0.3, 0.45)), float(rng.uniform(0.3, 0.45))
        gross /= 1.0 - fw * fh
        width, depth = np.sqrt(gross * aspect), np.sqrt(gross / aspect)
        notch = (fw * width, fh * depth)
    else:
        width, depth = np.sqrt(gross * aspect), np.sqrt(gross / aspect)
    if rng.random() < 0.5:
        width, depth = depth, width
        notch = None if notch is None else (notch[1], notch[0])
    layout = bsp_split(float(width), float(depth), notch, rooms, rng, params.exterior_wall, params.interior_wall,
                       params.min_room_side * 0.95)
    if layout is None:
        return None
    lo, hi = 0.7, 1.4
    for _ in range(40):  # bisection on the scale factor: interior area is monotonic in it
        mid = 0.5 * (lo + hi)
        if _area_at(layout, mid) < target:
            lo = mid
        else:
            hi = mid
    layout = scale_layout(layout, 0.5 * (lo + hi))
    if any(min(c.interior()[2] - c.interior()[0], c.interior()[3] - c.interior()[1]) < params.min_room_side - 0.3
           for c in layout.leaves):
        return None
    if not place_doors(layout, rng, params.door_width, params.loop_probability):
        return None
    place_windows(layout, rng, params.window_probability)
    return layout if size.contains(layout.interior_area()) else None


def _rooms(layout: Layout) -> list[Room]:
    """Name rooms room_1.. by position (south-west first) and give them kinds by size."""
    interiors = [c.interior() for c in layout.leaves]
    order_pos = sorted(range(len(interiors)), key=lambda i: (round(interiors[i][1], 3), round(interiors[i][0], 3)))
    areas = np.array([(r[2] - r[0]) * (r[3] - r[1]) for r in interiors])
    kinds = [""] * len(interiors)
    ranked = [int(i) for i in np.argsort(-areas, kind="stable")]
    k = 0
    for i in ranked:
        if areas[i] < SMALL_ROOM_M2 and k >= 4:
            kinds[i] = "bath"
        else:
            kinds[i] = ROOM_KIND_ORDER[k % len(ROOM_KIND_ORDER)]
            k += 1
    rooms = [Room("", "", 0, 0, 1, 1)] * len(interiors)
    for n, i in enumerate(order_pos):
        x0, y0, x1, y1 = interiors[i]
        rooms[i] = Room(f"room_{n + 1}", kinds[i], x0, y0, x1, y1)
    return rooms


def _portals(layout: Layout, leaf: int, depth: float = 0.5) -> np.ndarray:
    pts = []
    for s, op, a, b in layout.doors:
        if leaf not in (a, b):
            continue
        split = layout.splits[s][0]
        mid = 0.5 * (op.lo + op.hi)
        c = split.coord + (split.across_lo - depth if leaf == a else split.across_hi + depth)
        pts.append((mid, c) if split.axis == "x" else (c, mid))
    return np.array(pts, dtype=np.float64).reshape(-1, 2)


def _assemble(layout: Layout, params: GeneratorParams, placed: list[Placed], rooms: list[Room]):
    builder = MeshBuilder()
    build_structure(builder, layout.walls(), layout.footprint(), layout.outline(),
                    [c.interior() for c in layout.leaves] + layout.door_rects(),
                    [c.interior() for c in layout.leaves], params.wall_height)
    objects = []
    for inst, piece in enumerate(placed, start=1):
        for part in piece.parts:
            builder.add(part, inst, CLASS_OBJECT)
        allv = np.vstack([p[0] for p in piece.parts])
        objects.append(SceneObject(inst, category_of(piece.kind), rooms[piece.room_index].name,
                                   allv.min(axis=0), allv.max(axis=0)))
    return builder.build(), objects


def generate_scene(size: str = "medium", seed: int = 0, params: GeneratorParams | None = None) -> Scene:
    """Generate a furnished apartment of a size class ('small' | 'medium' | 'large' | 'xlarge'), by seed.

    Raises SceneError for an unknown size class or when no valid layout is found within
    `params.max_attempts` attempts.
    """
    if size not in SIZE_CLASSES:
        raise SceneError(f"unknown size class {size!r}; expected one of {sorted(SIZE_CLASSES)}")
    params = params or GeneratorParams()
    size_class = SIZE_CLASSES[size]
    for attempt in range(params.max_attempts):
        rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, attempt])
        layout = _make_layout(size_class, params, rng)
        if layout is None:
            continue
        scene = _furnish(layout, size, seed, params, rng)
        if scene is not None:
            return scene
    raise SceneError(f"could not generate a valid {size} scene for seed {seed} in {params.max_attempts} attempts")


def _furnish(layout: Layout, size: str, seed: int, params: GeneratorParams, rng: np.random.Generator) -> Scene | None:
    rooms = _rooms(layout)
    res = params.grid_resolution
    shape = (int(np.ceil(layout.depth / res)), int(np.ceil(layout.width / res)))
    raster = BlockedRaster(np.zeros(2), shape, res)
    if layout.notch is not None:
        raster.mark((layout.width - layout.notch[0], layout.depth - layout.notch[1], layout.width, layout.depth))
    for rect in wall_footprints(layout.walls(), params.wall_height, params.robot_height):
        raster.mark(rect)
    zones = layout.door_clearance_zones(params.door_clearance)
    placer = FurniturePlacer(raster, zones, rng, params.robot_radius)
    contexts = [RoomContext(i, c.interior(), _portals(layout, i)) for i, c in enumerate(layout.leaves)]
    for ctx in sorted(contexts, key=lambda c: -rooms[c.index].area_m2):
        placer.place_room(ctx, rooms[ctx.index].kind, params.furniture_density)
    placed = list(placer.placed)
    living = max(range(len(rooms)), key=lambda i: (rooms[i].kind == "living", rooms[i].area_m2))

    for _ in range(12):  # verify with the mesh-based ground truth; drop offending objects
        (vertices, triangles, tri_inst, tri_cls), objects = _assemble(layout, params, placed, rooms)
        scene = Scene(name=f"{size}_{seed}", vertices=vertices, triangles=triangles, triangle_instance=tri_inst,
                      triangle_class=tri_cls, objects=objects, start_poses=np.zeros((0, 3)), gt_samples={},
                      size_class=size, seed=seed, wall_height=params.wall_height, rooms=rooms)
        grid = scene.ground_truth(res, params.robot_height, params.robot_radius)
        region = _room_mask(grid, rooms[living])
        try:
            poses = select_start_poses(grid, params.num_start_poses, rng, region=region, spacing=params.start_spacing)
        except ValueError:
            return None
        reach = reachable_from(grid, poses[:1, :2])
        bad_room = _first_bad_room(grid, reach, rooms)
        if bad_room is None:
            break
        victims = [k for k, p in enumerate(placed) if p.room_index == bad_room]
        if not victims:
            return None
        placed.pop(victims[-1])
    else:
        return None
    grid.reachable = reach
    scene.start_poses = np.ascontiguousarray(poses, dtype=np.float64)
    scene.gt_samples = sample_exposed_instances(scene, [o.instance_id for o in objects], rng,
                                                params.samples_per_object)
    return scene


def _room_mask(grid, room: Room) -> np.ndarray:
    h, w = grid.free.shape
    xs = grid.origin[0] + (np.arange(w) + 0.5) * grid.resolution
    ys = grid.origin[1] + (np.arange(h) + 0.5) * grid.resolution
    return ((ys >= room.y_min) & (ys < room.y_max))[:, None] & ((xs >= room.x_min) & (xs < room.x_max))[None, :]


def _first_bad_room(grid, reach: np.ndarray, rooms: list[Room], pocket_m2: float = 0.3) -> int | None:
    """Index of a room with no reachable floor or with a robot-free pocket cut off from the rest."""
    labels, _ = ndimage.label(grid.robot_free & ~reach)
    cell = grid.resolution**2
    sizes = np.bincount(labels.ravel())
    for i, room in enumerate(rooms):
        mask = _room_mask(grid, room)
        if (reach & mask).sum() * cell < 1.0:
            return i
        ids = np.unique(labels[mask & (labels > 0)])
        if len(ids) and sizes[ids].max() * cell >= pocket_m2:
            return i
    return None
