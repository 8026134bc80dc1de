"""Validation and propagation of covariances (m^2): stacked 3x3 station blocks, and full
(3n, 3n) matrices in station order (x, y, z of station 0, then of station 1, ...).

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.

Modules: :mod:`.checks` (validation), :mod:`.inverse`, :mod:`.blocks` and :mod:`.epochs`.
"""

from geodesy.covariance.blocks import (
    block_diagonal,
    blocks_of,
    cov_from_sigma_corr,
    has_correlations,
    per_station,
    propagate,
)
from geodesy.covariance.checks import (
    ASYMMETRIC,
    INDEFINITE,
    MAX_VARIANCE,
    NOT_FINITE,
    PSD_RTOL,
    SYMMETRY_RTOL,
    SYMMETRY_TILE,
    TOO_LARGE,
    block_defects,
    cholesky_failure,
    defect_text,
    defects_and_rows,
    station_label,
    validate_covariances,
    validate_full_covariance,
)
from geodesy.covariance.epochs import CombinedCovariance, EpochCovariances, epoch_covariances
from geodesy.covariance.inverse import inverse_spd, inverse_spd_rows

__all__ = [
    "ASYMMETRIC",
    "INDEFINITE",
    "MAX_VARIANCE",
    "NOT_FINITE",
    "PSD_RTOL",
    "SYMMETRY_RTOL",
    "SYMMETRY_TILE",
    "TOO_LARGE",
    "CombinedCovariance",
    "EpochCovariances",
    "block_defects",
    "block_diagonal",
    "blocks_of",
    "cholesky_failure",
    "cov_from_sigma_corr",
    "defect_text",
    "defects_and_rows",
    "epoch_covariances",
    "has_correlations",
    "inverse_spd",
    "inverse_spd_rows",
    "per_station",
    "propagate",
    "station_label",
    "validate_covariances",
    "validate_full_covariance",
]
