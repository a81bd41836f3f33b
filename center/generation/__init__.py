"""Task generation (exploration: paper section 4.1; reconstruction: section 4.2)."""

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
from center.generation.reconstruction import (
    VIEW_REJECTIONS,
    CompleterLike,
    ObjectAssessment,
    ObjectObservation,
    ObjectScores,
    ReconstructionResult,
    ReconstructionTask,
    ViewSearch,
    behind_observed_surface,
    camera_frames,
    cone_candidates,
    estimate_normals,
    generate_reconstruction_tasks,
    incompleteness_scores,
    look_at,
    orient_normals_by_scan,
    sample_uniform_surface,
    score_object,
    visible_points,
)
from center.generation.reconstruction_params import ReconstructionParams
from center.generation.viewpoint_history import ViewpointHistory, ViewpointRecord, view_directions

__all__ = [
    "CompleterLike",
    "ExplorationParams",
    "ExplorationResult",
    "ExplorationTask",
    "extract_frontier_cells",
    "farthest_point_sampling",
    "filter_frontier_segments",
    "frontier_mask",
    "frontier_visibility",
    "generate_exploration_tasks",
    "ObjectAssessment",
    "ObjectObservation",
    "ObjectScores",
    "ReconstructionParams",
    "ReconstructionResult",
    "ReconstructionTask",
    "VIEW_REJECTIONS",
    "ViewSearch",
    "ViewpointHistory",
    "ViewpointRecord",
    "behind_observed_surface",
    "camera_frames",
    "cone_candidates",
    "estimate_normals",
    "generate_reconstruction_tasks",
    "incompleteness_scores",
    "look_at",
    "orient_normals_by_scan",
    "sample_uniform_surface",
    "score_object",
    "view_directions",
    "visible_points",
]
