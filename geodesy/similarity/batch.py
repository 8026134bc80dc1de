"""Many similarity problems at once: one vectorised iteration over a stack of epoch pairs.

:func:`estimate_similarity_batch` runs the estimator of :func:`estimate_similarity`
(conditioning, isotropic or identity start, Gauss-Newton / Gauss-Helmert / modified
Gauss-Helmert steps, the convergence rule, the KCR covariance) on ``B`` problems of
``n`` stations as arrays with a leading batch axis, so that the Python overhead of a
call is paid once for all of them. Stations absent from a problem are masked out
(their weight is zero). A problem whose data are bad (NaN, an invalid covariance,
fewer than 3 stations, collinear stations, a singular normal matrix, no convergence)
gets an error message and NaN results; the others are unaffected.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray
from geodesy.exceptions import InputShapeError, OptionError
from geodesy.options import EstimationOptions
from geodesy.similarity.batch_fit import fit_batch
from geodesy.similarity.batch_result import SimilarityBatch, concatenate

BATCH_METHODS = ("modified_gauss_helmert", "gauss_helmert", "gauss_newton", "isotropic")


def batch_runs(options: EstimationOptions) -> bool:
    """Whether :func:`estimate_similarity_batch` runs with ``options`` (else it refuses)."""
    return options.method in BATCH_METHODS and options.conditioning and options.centre is None


def estimate_similarity_batch(
    sources: ArrayLike,
    targets: ArrayLike,
    source_covs: ArrayLike,
    target_covs: ArrayLike,
    *,
    mask: ArrayLike | None = None,
    options: EstimationOptions | None = None,
) -> SimilarityBatch:
    """:func:`geodesy.estimate_similarity` of ``B`` problems at once.

    Parameters
    ----------
    sources, targets : (B, n, 3) array_like
        ECEF coordinates of epoch 1 ("from") and epoch 2 ("to") of each problem (m),
        stations in the same order in both.
    source_covs, target_covs : (B, n, 3, 3) array_like
        Per-station covariances (m^2).
    mask : (B, n) array_like of bool, optional
        Which stations each problem has (default: all); a masked station's values are
        ignored (they may be NaN).
    options : EstimationOptions, optional
        As for :func:`geodesy.estimate_similarity`; the methods of
        :data:`BATCH_METHODS`, with conditioning and the default centre.

    Returns
    -------
    SimilarityBatch
        Equal to looping :func:`geodesy.estimate_similarity` over the problems (to
        1e-12 relative, tested); a problem that would raise has an error message.

    Raises
    ------
    InputShapeError
        Shapes that do not stack.
    OptionError
        A method or option the batch does not run.

    See Also
    --------
    estimate_similarity
        One problem, with the full result.
    analyze_deformation_batch
        The deformation analysis of many epochs.
    """
    opts = options or EstimationOptions()
    if not batch_runs(opts):
        raise OptionError(
            f"estimate_similarity_batch: runs the methods {BATCH_METHODS} with conditioning "
            f"and the default centre; got method {opts.method!r}, conditioning "
            f"{opts.conditioning}, centre {opts.centre}."
        )
    src, tgt, cs, ct = stacked_inputs(
        sources, targets, source_covs, target_covs, "estimate_similarity_batch"
    )
    B, n = src.shape[:2]
    present = np.ones((B, n), dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if present.shape != (B, n):
        raise InputShapeError(f"estimate_similarity_batch: expected mask ({B}, {n}).")
    parts = [
        fit_batch(src[k], tgt[k], cs[k], ct[k], present[k], opts).estimate for k in chunks(B, n)
    ]
    return parts[0] if len(parts) == 1 else concatenate(parts)


def stacked_inputs(
    sources: ArrayLike,
    targets: ArrayLike,
    source_covs: ArrayLike,
    target_covs: ArrayLike,
    context: str,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The stacks of a batch as float arrays, (B, n, 3) twice and (B, n, 3, 3) twice
    (``InputShapeError``, naming ``context``, when they do not stack)."""
    src = np.asarray(sources, dtype=float)
    tgt = np.asarray(targets, dtype=float)
    cs = np.asarray(source_covs, dtype=float)
    ct = np.asarray(target_covs, dtype=float)
    if src.ndim != 3 or src.shape[2] != 3 or tgt.shape != src.shape:
        raise InputShapeError(
            f"{context}: expected sources and targets (B, n, 3) alike, got "
            f"{src.shape} and {tgt.shape}."
        )
    B, n = src.shape[:2]
    if cs.shape != (B, n, 3, 3) or ct.shape != (B, n, 3, 3):
        raise InputShapeError(
            f"{context}: expected covariances ({B}, {n}, 3, 3), got {cs.shape} and {ct.shape}."
        )
    return src, tgt, cs, ct


CHUNK_STATIONS = 40_000
"""Stations (summed over problems) per vectorised pass."""


def chunks(B: int, n: int) -> Iterator[slice]:
    """Slices of the batch axis of ``B`` problems of ``n`` stations, parts of about
    :data:`CHUNK_STATIONS` stations.

    Parts whose arrays stay in cache: one pass over 100,000 problems costs twice what
    25 passes over 4,000 do.
    """
    size = max(1, CHUNK_STATIONS // max(n, 1))
    for k in range(0, B, size):
        yield slice(k, k + size)
