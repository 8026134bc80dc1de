"""Geodetic deformation analysis: ML 3-D similarity with per-station covariances."""

from geodesy.deformation import (
    DeformationBatch,
    DeformationResult,
    analyze_deformation,
    analyze_deformation_batch,
)
from geodesy.exceptions import (
    ConvergenceError,
    CovarianceError,
    DegenerateGeometryError,
    FrameError,
    GeodesyError,
    InputShapeError,
    OptionError,
    StationFileError,
    TimeBudgetError,
)
from geodesy.io import read_stations
from geodesy.options import (
    DETECTIONS,
    METHODS,
    MODELS,
    AnalysisOptions,
    EstimationOptions,
    SimilarityOptions,
)
from geodesy.pairing import EpochPair, pair_epochs
from geodesy.similarity import (
    PARAMETER_NAMES,
    Similarity,
    SimilarityBatch,
    SimilarityResult,
    estimate_similarity,
    estimate_similarity_batch,
)
from geodesy.stations import StationSet

__all__ = [
    "DETECTIONS",
    "METHODS",
    "MODELS",
    "PARAMETER_NAMES",
    "AnalysisOptions",
    "ConvergenceError",
    "CovarianceError",
    "DeformationBatch",
    "DeformationResult",
    "DegenerateGeometryError",
    "EpochPair",
    "EstimationOptions",
    "FrameError",
    "GeodesyError",
    "InputShapeError",
    "OptionError",
    "Similarity",
    "SimilarityBatch",
    "SimilarityOptions",
    "SimilarityResult",
    "StationFileError",
    "StationSet",
    "TimeBudgetError",
    "analyze_deformation",
    "analyze_deformation_batch",
    "estimate_similarity",
    "estimate_similarity_batch",
    "pair_epochs",
    "read_stations",
]
