"""Reconstruction-quality metrics of the center (the paper's section 6, O-Comp and O-RMS)."""

from center.evaluation.objects import DEFAULT_TAU, ObjectScore, match_instances, mean_scores, object_metrics

__all__ = ["DEFAULT_TAU", "ObjectScore", "match_instances", "mean_scores", "object_metrics"]
