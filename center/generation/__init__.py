"""Task generation (exploration: paper section 4.1)."""

from center.generation.exploration import (
    ExplorationResult,
    ExplorationTask,
    frontier_visibility,
    generate_exploration_tasks,
)
from center.generation.exploration_params import ExplorationParams
from center.generation.frontiers import (
    extract_frontier_cells,
    farthest_point_sampling,
    filter_frontier_segments,
    frontier_mask,
)

__all__ = [
    "ExplorationParams",
    "ExplorationResult",
    "ExplorationTask",
    "extract_frontier_cells",
    "farthest_point_sampling",
    "filter_frontier_segments",
    "frontier_mask",
    "frontier_visibility",
    "generate_exploration_tasks",
]
