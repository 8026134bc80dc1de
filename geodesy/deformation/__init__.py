"""Deformation analysis: global and per-station tests, stable-point detection."""

from geodesy.deformation.analysis import DeformationResult, StationRecord, analyze_deformation
from geodesy.deformation.statistics import Ellipse, GlobalTest, global_test
from geodesy.options import DETECTIONS

__all__ = [
    "DETECTIONS",
    "DeformationResult",
    "Ellipse",
    "GlobalTest",
    "StationRecord",
    "analyze_deformation",
    "global_test",
]
