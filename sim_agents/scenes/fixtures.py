"""A tiny hand-built reference scene shared by every package's tests.

Why it exists: sensor, occupancy-mapping and mission tests need a world that is small,
fast to build (milliseconds) and easy to reason about by hand.  `two_room_scene()` is that
world: two rooms side by side (8 m x 5 m outside), one 1.0 m doorway in the middle wall,
a table and a chair in the west room and a shelf (open front, facing +y) against the
south wall of the east room.  Keep it tiny and stable: other tests hard-code its layout.

Layout (outer footprint [0, 8] x [0, 5], exterior walls 0.2 m, wall height 2.6 m):

* west room interior  x in [0.2, 3.94], y in [0.2, 4.8]  ("room_1", living)
* middle wall          x in [3.94, 4.06] with a doorway y in [2.0, 3.0]
* east room interior  x in [4.06, 7.8], y in [0.2, 4.8]  ("room_2", office)
* table (id 1) centred at (2.0, 2.5), 1.2 x 0.8 m, 0.75 m high
* chair (id 2) centred at (2.0, 1.5), facing +y (towards the table)
* shelf (id 3) centred at (6.0, 0.42), 1.0 m wide, 0.4 m deep, 1.6 m high, open towards +y
* 8 robot start poses in the west room, rows y = 4.2 and 3.4 (x = 0.8, 1.8, 2.8) plus
  (0.7, 2.3) and (3.4, 2.5), all facing +x
"""

from __future__ import annotations

import numpy as np

from .architecture import Opening, WallSegment, build_structure
from .exposure import sample_exposed_instances
from .furniture import build_chair, build_shelf, build_table
from .model import CLASS_OBJECT, Room, Scene, SceneObject
from .primitives import MeshBuilder, transform_part

TWO_ROOM_SHELF_BOARDS = 4


def two_room_scene(samples_per_object: int = 2000) -> Scene:
    """Build the 2-room reference scene described in the module docstring (deterministic)."""
    height = 2.6
    te, ti = 0.2, 0.12
    rooms = [Room("room_1", "living", te, te, 4.0 - ti / 2, 5.0 - te),
             Room("room_2", "office", 4.0 + ti / 2, te, 8.0 - te, 5.0 - te)]
    walls = [
        WallSegment("x", 0.0, 8.0, 0.0, te, exterior=-1),
        WallSegment("x", 0.0, 8.0, 5.0 - te, 5.0, exterior=+1),
        WallSegment("y", 0.0, 5.0, 0.0, te, exterior=-1),
        WallSegment("y", 0.0, 5.0, 8.0 - te, 8.0, exterior=+1,
                    openings=(Opening(1.8, 3.2, "window"),)),
        WallSegment("y", te, 5.0 - te, 4.0 - ti / 2, 4.0 + ti / 2, exterior=0,
                    openings=(Opening(2.0, 3.0, "door"),)),
    ]
    floor_rects = [(r.x_min, r.y_min, r.x_max, r.y_max) for r in rooms] + [(4.0 - ti / 2, 2.0, 4.0 + ti / 2, 3.0)]
    builder = MeshBuilder()
    build_structure(builder, walls, footprint=[(0.0, 0.0, 8.0, 5.0)],
                    outline=np.array([[0, 0], [8, 0], [8, 5], [0, 5]], dtype=np.float64),
                    floor_rects=floor_rects, ceiling_rects=[(r.x_min, r.y_min, r.x_max, r.y_max) for r in rooms],
                    height=height)
    pieces = [
        (1, "table", "room_1", build_table(1.2, 0.8, 0.75), 0.0, (2.0, 2.5)),
        (2, "chair", "room_1", build_chair(0.45, 0.45, 0.9), 0.0, (2.0, 1.5)),
        (3, "shelf", "room_2", build_shelf(1.0, 0.4, 1.6, boards=TWO_ROOM_SHELF_BOARDS, divider=False), 0.0, (6.0, 0.42)),
    ]
    objects = []
    for inst, cat, room, parts, yaw, (x, y) in pieces:
        world = [transform_part(p, yaw, (x, y, 0.002)) for p in parts]
        for part in world:
            builder.add(part, inst, CLASS_OBJECT)
        allv = np.vstack([p[0] for p in world])
        objects.append(SceneObject(inst, cat, room, allv.min(axis=0), allv.max(axis=0)))
    vertices, triangles, tri_inst, tri_cls = builder.build()
    start = np.array([[0.8, 4.2, 0.0], [1.8, 4.2, 0.0], [2.8, 4.2, 0.0], [0.8, 3.4, 0.0],
                      [1.8, 3.4, 0.0], [2.8, 3.4, 0.0], [0.7, 2.3, 0.0], [3.4, 2.5, 0.0]], dtype=np.float64)
    scene = Scene(name="two_room", vertices=vertices, triangles=triangles, triangle_instance=tri_inst,
                  triangle_class=tri_cls, objects=objects, start_poses=start, gt_samples={},
                  size_class="custom", seed=0, wall_height=height, rooms=rooms)
    scene.gt_samples = sample_exposed_instances(scene, [o.instance_id for o in objects], np.random.default_rng(0),
                                                samples_per_object)
    return scene
