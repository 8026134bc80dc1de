"""What a batch of estimates returns: :class:`SimilarityBatch`, arrays over the problems."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from geodesy._typing import BoolArray, FloatArray
from geodesy.options import Uncertainty
from geodesy.similarity._result import SimilarityResult


class PerProblem:
    """What a batch's result says of its ``B`` problems: how many, and which have one."""

    errors: tuple[str | None, ...]

    def __len__(self) -> int:
        return len(self.errors)

    @property
    def ok(self) -> BoolArray:
        """(B,) bool: the problems (epochs) with a result, ``errors`` None."""
        return np.array([e is None for e in self.errors])


@dataclass(frozen=True)
class SimilarityBatch(PerProblem):
    """The estimates of ``B`` problems (NaN rows where ``errors`` names a problem).

    Attributes
    ----------
    parameters : (B, 7) ndarray
        ``tx, ty, tz`` (m), ``rx, ry, rz`` (mas), scale change (ppb): the order and the
        position-vector convention of :data:`geodesy.similarity.PARAMETER_NAMES`.
    covariance : (B, 7, 7) ndarray
        A-priori (KCR) covariance of ``parameters``; zero rows for fixed parameters.
    centroid_displacement : (B, 3) ndarray
        ``S c + t - c`` at the source centroid ``c`` of each problem (m).
    cost : (B,) ndarray
        ``J`` (dimensionless); ``2J ~ chi2(dof)`` when the covariances are right.
    dof : (B,) ndarray of int
        ``3 n_b - m`` with ``n_b`` the stations present in problem ``b``.
    iterations : (B,) ndarray of int
    converged : (B,) ndarray of bool
    errors : tuple of (str or None)
        Why a problem has no estimate (None where it has one).
    uncertainty : {"apriori", "aposteriori"}
        Which covariance :attr:`reported_sigmas` give (the option of the estimate).
    """

    parameters: FloatArray
    covariance: FloatArray
    centroid_displacement: FloatArray
    cost: FloatArray
    dof: NDArray[np.int64]
    iterations: NDArray[np.int64]
    converged: BoolArray
    errors: tuple[str | None, ...]
    uncertainty: Uncertainty = "apriori"

    @property
    def sigmas(self) -> FloatArray:
        """(B, 7) a-priori standard deviations of ``parameters``."""
        return np.sqrt(np.diagonal(self.covariance, axis1=1, axis2=2))

    @property
    def variance_factor(self) -> FloatArray:
        """(B,) ``2 J / dof`` (dimensionless)."""
        return 2.0 * self.cost / self.dof

    @property
    def reported_sigmas(self) -> FloatArray:
        """(B, 7) the sigmas ``uncertainty`` names: a priori, or scaled by the variance factor."""
        if self.uncertainty == "aposteriori":
            return self.sigmas * np.sqrt(self.variance_factor)[:, None]
        return self.sigmas

    @classmethod
    def of(
        cls, rows: Sequence[SimilarityResult | str], uncertainty: Uncertainty = "apriori"
    ) -> SimilarityBatch:
        """A batch from single estimates (a str: the error of that problem)."""
        out = empty_batch(len(rows), [r if isinstance(r, str) else None for r in rows], uncertainty)
        for b, r in enumerate(rows):
            if not isinstance(r, str):
                out.parameters[b] = r.parameters
                out.covariance[b] = r.covariance
                out.centroid_displacement[b] = r.centroid_displacement
                out.cost[b] = r.cost
                out.dof[b] = r.dof
                out.iterations[b] = r.iterations
                out.converged[b] = r.converged
        return out

    def take(self, index: Sequence[int] | NDArray[np.int64]) -> SimilarityBatch:
        """The problems ``index``, in that order."""
        idx = np.asarray(index, dtype=int)
        arrays = {f: getattr(self, f)[idx] for f in _ARRAY_FIELDS}
        errors = tuple(self.errors[i] for i in idx.tolist())
        return SimilarityBatch(**arrays, errors=errors, uncertainty=self.uncertainty)


_ARRAY_FIELDS = (
    "parameters",
    "covariance",
    "centroid_displacement",
    "cost",
    "dof",
    "iterations",
    "converged",
)


def concatenate(parts: Sequence[SimilarityBatch]) -> SimilarityBatch:
    """The problems of ``parts`` one after the other (the same ``uncertainty``)."""
    arrays: dict[str, Any] = {
        f: np.concatenate([getattr(p, f) for p in parts]) for f in _ARRAY_FIELDS
    }
    errors = tuple(e for p in parts for e in p.errors)
    return SimilarityBatch(**arrays, errors=errors, uncertainty=parts[0].uncertainty)


def empty_batch(
    B: int, errors: Sequence[str | None], uncertainty: Uncertainty = "apriori"
) -> SimilarityBatch:
    """A batch of ``B`` problems of which none has an estimate (NaN figures), each failed
    for its ``errors`` entry."""
    nan = np.full
    return SimilarityBatch(
        nan((B, 7), np.nan),
        nan((B, 7, 7), np.nan),
        nan((B, 3), np.nan),
        nan(B, np.nan),
        np.zeros(B, dtype=np.int64),
        np.zeros(B, dtype=np.int64),
        np.zeros(B, dtype=bool),
        tuple(errors),
        uncertainty,
    )
