"""Travel costs and routes on the occupancy grid."""

from center.planning.grid_paths import PlanningGrid

__all__ = ["PlanningGrid"]
