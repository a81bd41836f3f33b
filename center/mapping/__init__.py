"""2D occupancy mapping of the center (no transport, no simulator)."""

from center.mapping.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, OccupancyParams
from center.mapping.raycast2d import SegmentSamples, sample_segments

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "OccupancyGrid", "OccupancyParams", "SegmentSamples", "sample_segments"]
