"""Travel costs and routes on the occupancy grid."""

from center.planning.grid_paths import PlanningGrid, densify_trail

__all__ = ["PlanningGrid", "densify_trail"]
