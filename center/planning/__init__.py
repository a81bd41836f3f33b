"""Travel costs and routes on the occupancy grid."""

from center.planning.grid_paths import PlanningGrid, densify_trail
from center.planning.polylines import distance_to_polyline, project_on_segments

__all__ = ["PlanningGrid", "densify_trail", "distance_to_polyline", "project_on_segments"]
