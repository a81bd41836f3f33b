"""Procedural single-floor indoor scenes with ground truth: the simulator's world.

Public entry points: `generate_scene` (furnished apartments by size class and seed),
`Scene` (mesh + labels + objects + start poses + ground-truth samples, save/load/from_mesh),
`free_space_grid` / `GroundTruthGrid` (robot free space from the mesh), `render_floor_plan`,
`two_room_scene` (the tiny shared test world) and the CLI hooks `add_scene_commands` /
`run_scene_command`.
"""

from .cli import add_scene_commands, run_scene_command
from .fixtures import two_room_scene
from .floor_plan import render_floor_plan
from .generator import SIZE_CLASSES, GeneratorParams, SizeClass, generate_scene
from .ground_truth import GroundTruthGrid, free_space_grid, select_start_poses
from .model import (
    CATEGORIES,
    CLASS_CEILING,
    CLASS_FLOOR,
    CLASS_OBJECT,
    CLASS_WALL,
    INVALID_PRIMITIVE,
    Room,
    Scene,
    SceneError,
    SceneObject,
)

__all__ = [
    "CATEGORIES",
    "CLASS_CEILING",
    "CLASS_FLOOR",
    "CLASS_OBJECT",
    "CLASS_WALL",
    "INVALID_PRIMITIVE",
    "SIZE_CLASSES",
    "GeneratorParams",
    "GroundTruthGrid",
    "Room",
    "Scene",
    "SceneError",
    "SceneObject",
    "SizeClass",
    "add_scene_commands",
    "free_space_grid",
    "generate_scene",
    "render_floor_plan",
    "run_scene_command",
    "select_start_poses",
    "two_room_scene",
]
