"""The input checks of the estimators, in a leaf module: the coordinates of both epochs
and the geometry of the stations.

:func:`geodesy.estimate_similarity` and :func:`geodesy.analyze_deformation` check their
points here; the batch (:mod:`geodesy.similarity.batch_fit`) applies the same collinearity
threshold to every problem at once.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from geodesy._typing import FloatArray
from geodesy.conditioning import centroid
from geodesy.covariance import station_label
from geodesy.exceptions import DegenerateGeometryError, InputShapeError
from geodesy.limits import MAX_COORDINATE

COLLINEAR_RTOL = 1e-9
"""Second singular value of the centred source, relative to the first, below which
the stations count as collinear."""


def validate_points(
    source: ArrayLike, target: ArrayLike, ids: Sequence[str] | None, context: str
) -> tuple[FloatArray, FloatArray]:
    """The coordinates of both epochs as float arrays (n, 3), m: shapes that match, ids
    of the right length, finite values within :data:`MAX_COORDINATE`, naming the station
    (``InputShapeError``, its message after ``context``, e.g. ``"estimate_similarity: "``)."""
    src = np.asarray(source, dtype=float)
    tgt = np.asarray(target, dtype=float)
    if src.ndim != 2 or src.shape[1] != 3:
        raise InputShapeError(f"{context}Expected `source` to have shape (n, 3), got {src.shape}.")
    if tgt.shape != src.shape:
        raise InputShapeError(
            f"{context}Expected `target` to have shape {src.shape} like `source`, got {tgt.shape}."
        )
    if ids is not None and len(ids) != src.shape[0]:
        raise InputShapeError(f"{context}got {len(ids)} ids for {src.shape[0]} stations.")
    for name, arr in (("source", src), ("target", tgt)):
        if np.isfinite(arr).all() and np.abs(arr).max(initial=0.0) <= MAX_COORDINATE:
            continue  # the common case, without per-station reductions
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputShapeError(f"{context}`{name}` of {station_label(i, ids)} holds NaN or inf.")
        huge = (np.abs(arr) > MAX_COORDINATE).any(axis=1)
        if huge.any():
            i = int(np.argmax(huge))
            raise InputShapeError(
                f"{context}`{name}` of {station_label(i, ids)} exceeds {MAX_COORDINATE:g} "
                "in magnitude."
            )
    return src, tgt


GRAM_CLEAR_RATIO = 1e-12
"""Eigenvalue ratio of the centred scatter matrix above which the stations are clearly not
collinear (singular-value ratio 1e-6, far above :data:`COLLINEAR_RTOL`)."""


def check_geometry(src: FloatArray, context: str) -> None:
    """Refuse coincident or collinear stations ``src`` (n, 3), m
    (``DegenerateGeometryError`` after ``context``): the rotation about their line would
    not be determined."""
    x = src - centroid(src)
    # The 3x3 scatter matrix settles the common case with one product: its eigenvalues are
    # the squared singular values, exact to ~1e-16 of the largest. Only a network near the
    # collinearity threshold needs the SVD of the (n, 3) array, whose squares would drown.
    eig = np.linalg.eigvalsh(x.T @ x)
    if eig[2] > 0 and eig[1] > GRAM_CLEAR_RATIO * eig[2]:
        return
    sv = np.linalg.svd(x, compute_uv=False)
    if not sv[0] > 0:
        raise DegenerateGeometryError(f"{context}all stations coincide.")
    if sv[1] <= COLLINEAR_RTOL * sv[0]:
        raise DegenerateGeometryError(
            f"{context}the stations are collinear: the rotation about their line is not "
            "determined (need 3 non-collinear stations)."
        )
