"""Inverses of symmetric positive-definite 3x3 blocks, all stations at once, naming the
station whose block is not one."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from geodesy import packed
from geodesy._typing import FloatArray
from geodesy.covariance.checks import station_label
from geodesy.exceptions import CovarianceError


def inverse_spd(
    cov: FloatArray, *, ids: Sequence[str] | None = None, context: str = ""
) -> FloatArray:
    """Invert a stack of symmetric positive-definite 3x3 blocks.

    Closed form (adjugate over determinant), ten times faster than a batched
    LAPACK call for 3x3 blocks; positive definiteness is checked on the leading
    principal minors (Sylvester's criterion), which the formula computes anyway.

    Parameters
    ----------
    cov : (n, 3, 3) ndarray
        Combined covariances ``S V S^T + V'`` (any consistent unit).

    Returns
    -------
    (n, 3, 3) ndarray
        The weight matrices (inverse unit).

    Raises
    ------
    CovarianceError
        A block is not positive definite (e.g. both epochs have a zero
        covariance for that station); the message names the station.

    Examples
    --------
    >>> inverse_spd(np.diag([4.0, 2.0, 1.0])[None])[0]
    array([[0.25, 0.  , 0.  ],
           [0.  , 0.5 , 0.  ],
           [0.  , 0.  , 1.  ]])
    """
    return packed.unpack(inverse_spd_rows(packed.pack(cov), ids=ids, context=context))


def inverse_spd_rows(
    rows: FloatArray, *, ids: Sequence[str] | None = None, context: str = ""
) -> FloatArray:
    """:func:`inverse_spd` of packed blocks (6, n) (:mod:`geodesy.packed`), packed."""
    inv, bad = packed.inverse(rows)
    if bad.any():
        i = int(np.argmax(bad))
        raise CovarianceError(
            f"{context}the combined covariance S V S^T + V' of {station_label(i, ids)} is not "
            "positive definite: at least one epoch must give it a regular covariance."
        )
    return inv
