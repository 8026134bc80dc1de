"""Geodetic deformation analysis: ML 3-D similarity with per-station covariances."""

from geodesy.deformation import DeformationResult, analyze_deformation
from geodesy.exceptions import (
    ConvergenceError,
    CovarianceError,
    DegenerateGeometryError,
    FrameError,
    GeodesyError,
    InputShapeError,
    StationFileError,
)
from geodesy.similarity import METHODS, PARAMETER_NAMES, SimilarityResult, estimate_similarity

__all__ = [
    "METHODS",
    "PARAMETER_NAMES",
    "ConvergenceError",
    "CovarianceError",
    "DeformationResult",
    "DegenerateGeometryError",
    "FrameError",
    "GeodesyError",
    "InputShapeError",
    "SimilarityResult",
    "StationFileError",
    "analyze_deformation",
    "estimate_similarity",
]
