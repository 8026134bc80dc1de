"""3-D similarity (Helmert) estimators of seed 001.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from geodesy.options import METHODS, MODELS
from geodesy.similarity._result import PARAMETER_NAMES, SimilarityResult
from geodesy.similarity.batch import estimate_similarity_batch
from geodesy.similarity.batch_result import SimilarityBatch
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
