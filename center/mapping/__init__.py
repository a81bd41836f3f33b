"""Mapping of the center: 2D occupancy, TSDF, object instances (no transport, no simulator)."""

from center.mapping.body_mask import body_mask
from center.mapping.instances import ObjectInstance, ObjectMap, ObjectMapParams, grid_normals
from center.mapping.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, OccupancyParams
from center.mapping.raycast2d import SegmentSamples, sample_segments
from center.mapping.segmentation import (
    FrameView,
    GeometricParams,
    GeometricSegmenter,
    GroundTruthSegmenter,
    Segmentation,
    Segmenter,
    frame_points_grid,
)
from center.mapping.tsdf import TSDFMap, TSDFParams, VoxelVotes, backproject

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "OccupancyGrid", "OccupancyParams", "SegmentSamples", "sample_segments",
           "TSDFMap", "TSDFParams", "VoxelVotes", "backproject", "body_mask", "ObjectInstance", "ObjectMap",
           "ObjectMapParams", "grid_normals", "FrameView", "GeometricParams", "GeometricSegmenter",
           "GroundTruthSegmenter", "Segmentation", "Segmenter", "frame_points_grid"]
