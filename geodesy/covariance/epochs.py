"""The covariances of two epochs as a fit uses them (:class:`EpochCovariances`) and the
combined covariance of their residuals (:class:`CombinedCovariance`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from geodesy import packed
from geodesy._typing import BoolArray, FloatArray
from geodesy.covariance.blocks import block_diagonal, blocks_of, per_station
from geodesy.covariance.checks import _validated_blocks, cholesky_failure, validate_full_covariance
from geodesy.exceptions import CovarianceError, InputShapeError


@dataclass(frozen=True)
class EpochCovariances:
    """The covariances of two epochs of n stations, as a fit uses them (m^2).

    Attributes
    ----------
    source, target : (n, 3, 3) ndarray
        Per-station blocks (of the full matrices when those are given).
    source_full, target_full : (3n, 3n) ndarray or None
        Full covariances in station order, when the fit uses correlations (both or
        neither: a blocks-only epoch is expanded to its block-diagonal matrix).
    cross : (3n, 3n) ndarray or None
        ``Cov(source noise, target noise)``, when given and used.
    """

    source: FloatArray
    target: FloatArray
    source_full: FloatArray | None = None
    target_full: FloatArray | None = None
    cross: FloatArray | None = None
    rows: tuple[FloatArray, FloatArray] | None = field(default=None, compare=False, repr=False)
    """The packed rows (6, n) of ``source`` and ``target`` when validation made them."""

    def packed_rows(self) -> tuple[FloatArray, FloatArray]:
        """``source`` and ``target`` as packed rows (6, n) (:mod:`geodesy.packed`), m^2."""
        if self.rows is not None:
            return self.rows
        return packed.pack(self.source), packed.pack(self.target)

    @property
    def full(self) -> bool:
        """Whether correlations between stations (or epochs) are used."""
        return self.source_full is not None

    def subset(self, mask: BoolArray) -> EpochCovariances:
        """The covariances of the stations in ``mask`` (sub-matrices: a subset of a
        Gaussian vector has the sub-covariance)."""
        rows = (3 * np.flatnonzero(mask)[:, None] + np.arange(3)).ravel()
        pick = None if not self.full else np.ix_(rows, rows)
        return EpochCovariances(
            self.source[mask],
            self.target[mask],
            None if self.source_full is None else self.source_full[pick],
            None if self.target_full is None else self.target_full[pick],
            None if self.cross is None else self.cross[pick],
        )

    def inflated(self, weights: FloatArray) -> EpochCovariances:
        """Covariances of station a divided by ``weights[a]`` (n,), correlations kept
        (``C_ab / sqrt(w_a w_b)``): the robust down-weighting of a station."""
        root = np.repeat(1.0 / np.sqrt(weights), 3)
        outer = np.outer(root, root)
        return EpochCovariances(
            self.source / weights[:, None, None],
            self.target / weights[:, None, None],
            None if self.source_full is None else self.source_full * outer,
            None if self.target_full is None else self.target_full * outer,
            None if self.cross is None else self.cross * outer,
        )


@dataclass(frozen=True)
class CombinedCovariance:
    """``V(S) = S~ Sigma S~^T + Sigma' - S~ C - C^T S~^T``, ``S~ = I_n (x) S``: the
    covariance of the residuals ``e = r' - S r - t`` of two epochs with full covariances
    ``Sigma``, ``Sigma'`` and cross covariance ``C`` (the full form of seed 001 eq. 12), as
    an operator on the matrices of ``epochs`` (never copied or scaled).

    Attributes
    ----------
    epochs : EpochCovariances
        With ``source_full`` and ``target_full`` (m^2); ``cross`` None when the epochs
        are independent.
    scale : float
        Factor of every product: ``1 / L^2`` of the conditioning gives conditioned units,
        1 gives m^2.
    ids : sequence of str, optional
        Station ids, to name the station where ``V`` is not positive definite.
    """

    epochs: EpochCovariances
    scale: float = 1.0
    ids: Sequence[str] | None = None

    def __post_init__(self) -> None:
        if self.epochs.source_full is None or self.epochs.target_full is None:
            raise InputShapeError("CombinedCovariance: both epochs need full covariances.")

    @property
    def source(self) -> FloatArray:
        """``Sigma`` (3n, 3n), m^2."""
        assert self.epochs.source_full is not None  # __post_init__
        return self.epochs.source_full

    @property
    def target(self) -> FloatArray:
        """``Sigma'`` (3n, 3n), m^2."""
        assert self.epochs.target_full is not None  # __post_init__
        return self.epochs.target_full

    @property
    def cross(self) -> FloatArray | None:
        """``C = Cov(source noise, target noise)`` (3n, 3n), m^2, or None."""
        return self.epochs.cross

    @property
    def n(self) -> int:
        return self.source.shape[0] // 3

    def blocks(self, S: FloatArray) -> FloatArray:
        """The (n, 3, 3) diagonal blocks of ``V(S)``."""
        b = S @ blocks_of(self.source) @ S.T + blocks_of(self.target)
        if self.cross is not None:
            SC = S @ blocks_of(self.cross)
            b = b - SC - SC.swapaxes(1, 2)
        return self.scale * b

    def matvec(self, S: FloatArray, x: FloatArray) -> FloatArray:
        """``V(S) x`` for ``x`` (3n, k) (two or four BLAS products)."""
        n, k = self.n, x.shape[1]
        y = per_station(S.T, x.reshape(n, 3, k)).reshape(3 * n, k)  # S~^T x
        out = per_station(S, (self.source @ y).reshape(n, 3, k)).reshape(3 * n, k)
        out += self.target @ x
        if self.cross is not None:
            out -= per_station(S, (self.cross @ x).reshape(n, 3, k)).reshape(3 * n, k)
            out -= self.cross.T @ y
        return self.scale * out

    def dense(self, S: FloatArray) -> FloatArray:
        """``V(S)`` formed (3n, 3n)."""
        n = self.n
        left = per_station(S, self.source.reshape(n, 3, 3 * n))  # S~ Sigma
        V = (left.reshape(-1, 3) @ S.T).reshape(3 * n, 3 * n)  # ... S~^T
        V += self.target
        if self.cross is not None:
            SC = per_station(S, self.cross.reshape(n, 3, 3 * n)).reshape(3 * n, 3 * n)
            V -= SC
            V -= SC.T
        V *= self.scale
        return V

    def factor(self, S: FloatArray) -> FloatArray:
        """The lower Cholesky factor (3n, 3n) of ``V(S)``.

        Raises
        ------
        CovarianceError
            ``V(S)`` is not positive definite; the message names the station.
        """
        try:
            return scipy.linalg.cholesky(
                self.dense(S), lower=True, overwrite_a=True, check_finite=False
            )
        except np.linalg.LinAlgError as err:
            raise CovarianceError(
                "estimate_similarity: the combined covariance "
                "S Sigma S^T + Sigma' - S C - C^T S^T is not positive definite: "
                f"{cholesky_failure(err, self.ids)}."
            ) from None


def epoch_covariances(
    source_cov: ArrayLike,
    target_cov: ArrayLike,
    cross_cov: ArrayLike | None,
    n: int,
    *,
    mode: str,
    ids: Sequence[str] | None = None,
    context: str = "",
) -> EpochCovariances:
    """Validate the covariances of two epochs: (n, 3, 3) blocks or (3n, 3n) full each,
    and an optional (3n, 3n) cross covariance.

    ``mode="blocks"`` keeps the diagonal blocks only (every correlation between
    stations and epochs dropped); ``"full"`` keeps the full matrices when any is given.
    """
    blocks: list[FloatArray] = []
    rows: list[FloatArray] = []
    fulls: list[FloatArray | None] = []
    for name, given in (("source_cov", source_cov), ("target_cov", target_cov)):
        arr = np.asarray(given, dtype=float)
        if arr.ndim == 2:
            f = validate_full_covariance(arr, n, name=name, ids=ids, context=context)
            blocks.append(blocks_of(f))
            rows.append(packed.pack(blocks[-1]))
            fulls.append(f)
        else:
            b, r = _validated_blocks(arr, n, name=name, ids=ids, context=context)
            blocks.append(b)
            rows.append(r)
            fulls.append(None)
    cross = None
    if cross_cov is not None:
        cross = validate_full_covariance(
            cross_cov, n, name="cross_cov", ids=ids, context=context, symmetric=False
        )
    if mode == "blocks" or (cross is None and all(f is None for f in fulls)):
        return EpochCovariances(blocks[0], blocks[1], rows=(rows[0], rows[1]))
    source, target = (
        block_diagonal(b) if f is None else f for b, f in zip(blocks, fulls, strict=True)
    )
    return EpochCovariances(blocks[0], blocks[1], source, target, cross, rows=(rows[0], rows[1]))
