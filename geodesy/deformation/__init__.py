"""Deformation analysis: global and per-station tests, stable-point detection."""

from geodesy.deformation.analysis import (
    DETECTIONS,
    DeformationResult,
    StationRecord,
    analyze_deformation,
)
from geodesy.deformation.statistics import Ellipse, GlobalTest, global_test

__all__ = [
    "DETECTIONS",
    "DeformationResult",
    "Ellipse",
    "GlobalTest",
    "StationRecord",
    "analyze_deformation",
    "global_test",
]
