"""3-D similarity (Helmert) estimators of seed 001."""

from geodesy.options import METHODS, MODELS
from geodesy.similarity._result import PARAMETER_NAMES, SimilarityResult
from geodesy.similarity.batch import SimilarityBatch, estimate_similarity_batch
from geodesy.similarity.estimate import estimate_similarity
from geodesy.similarity.transform import Similarity

__all__ = [
    "METHODS",
    "MODELS",
    "PARAMETER_NAMES",
    "Similarity",
    "SimilarityBatch",
    "SimilarityResult",
    "estimate_similarity",
    "estimate_similarity_batch",
]
