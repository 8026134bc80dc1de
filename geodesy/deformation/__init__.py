"""Deformation analysis: global and per-station tests, stable-point detection."""

from geodesy.deformation.analysis import analyze_deformation
from geodesy.deformation.batch import DeformationBatch, analyze_deformation_batch
from geodesy.deformation.results import DeformationResult, StationArrays, StationRecord
from geodesy.deformation.statistics import Ellipse, GlobalTest, GlobalTests, global_test
from geodesy.options import DETECTIONS

__all__ = [
    "DETECTIONS",
    "DeformationBatch",
    "DeformationResult",
    "Ellipse",
    "GlobalTest",
    "GlobalTests",
    "StationArrays",
    "StationRecord",
    "analyze_deformation",
    "analyze_deformation_batch",
    "global_test",
]
