"""The combined covariance of the residuals, ``V = Cov(e)``, and solves with it.

For the model ``e = r' - S r - t`` with source noise of covariance ``Sigma``, target
noise ``Sigma'`` and cross covariance ``C = Cov(source noise, target noise)``,

    V = S~ Sigma S~^T + Sigma' - S~ C - C^T S~^T,       S~ = I_n (x) S,

and eliminating the true positions exactly gives ``J = 1/2 e^T V^-1 e`` (the
full-covariance form of seed 001 eqs. 7-9). With per-station blocks and no cross
covariance ``V`` is block diagonal, ``V_a = S V[r_a] S^T + V[r'_a]`` (eq. 12), and
:class:`BlockWeights` inverts each 3x3 block. :class:`FullWeights` keeps ``V`` as an
operator (products with ``Sigma``, ``Sigma'``, ``C``, never formed per iteration) and
solves with it by iterative refinement on the Cholesky factor of ``V`` at a nearby
``S0``: ``S`` changes by parts in a million between iterations, so two or three
refinement steps reach rounding level, and one 3n x 3n factorisation serves the
whole iteration (it is redone at the current ``S`` when the refinement contracts
slowly). No inverse is formed.

The ML estimates of the true positions (eqs. 6, 39) generalise to
``r0 = r + (Sigma S~^T - C) V^-1 e`` and ``r0' = r' - (Sigma' - C^T S~^T) V^-1 e``:
:meth:`source_gain` and :meth:`target_gain` are those products.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from geodesy import packed
from geodesy._typing import FloatArray
from geodesy.covariance import CombinedCovariance, inverse_spd_rows, per_station
from geodesy.similarity._design import Design

REFINE_RTOL = 1e-15
"""A refinement step below this relative size ends the refinement (rounding level)."""
REFINE_MAX_STEPS = 12
SLOW_CONTRACTION = 0.05
"""Refactor at the current ``S`` when a refinement step shrinks the correction by less."""


def block_normal(rows: FloatArray, design: Design) -> FloatArray:
    """``A^T X A`` (..., 7, 7) for block-diagonal ``X`` of packed ``rows`` (6, ..., n), from
    moments of the design's points ``p`` (..., n, 3) (:mod:`._design`); the leading axes
    are a batch of problems.

    With ``U(p)[r, i] = sum_k p_k M[k, r, i]``:
    ``N_qq = M M : sum_a p p^T (x) X_a``, ``N_qt = M : sum_a p (x) X_a`` and
    ``N_tt = sum_a X_a``; each moment is one BLAS product over the stations.
    """
    p = design.points
    lead = p.shape[:-2]
    M = design.M.reshape(*lead, 9, 4)  # [(k, r), i]
    X = packed.moveaxis(rows, 0, -2)  # (..., 6, n)
    # (9, 9) [(k, m), (r, s)]: sum_a p_k p_m X_rs, reordered to [(k, r), (m, s)]
    moment2 = packed.moveaxis(packed.outer_products(p), 0, -2) @ X.swapaxes(-1, -2)
    moment2 = packed.EXPAND @ moment2 @ packed.EXPAND.T
    moment2 = np.swapaxes(moment2.reshape(*lead, 3, 3, 3, 3), -3, -2).reshape(*lead, 9, 9)
    moment1 = np.swapaxes(X @ p, -1, -2) @ packed.EXPAND.T  # (3, 9) [k, (r, s)]
    Mt = M.swapaxes(-1, -2)
    N = np.empty((*lead, 7, 7))
    N[..., :4, :4] = Mt @ moment2 @ M
    N[..., :4, 4:] = Mt @ moment1.reshape(*lead, 9, 3)
    N[..., 4:, :4] = np.swapaxes(N[..., :4, 4:], -1, -2)
    N[..., 4:, 4:] = (X.sum(axis=-1) @ packed.EXPAND.T).reshape(*lead, 3, 3)
    return 0.5 * (N + N.swapaxes(-1, -2))


@dataclass(frozen=True)
class BlockWeights:
    """Block-diagonal ``V`` and its inverse ``W`` (no cross-station correlation), as
    packed rows (6, n) of symmetric blocks (:mod:`geodesy.packed`).

    ``V_a = S Sigma_a S^T + Sigma'_a`` is one (6, 6) x (6, n) product and ``W_a`` its
    closed-form inverse: no stacked 3x3 product in the iteration.
    """

    cov_rows: FloatArray
    inv_rows: FloatArray
    source_rows: FloatArray
    target_rows: FloatArray
    S: FloatArray
    full: bool = False

    @classmethod
    def at(
        cls,
        source_rows: FloatArray,
        target_rows: FloatArray,
        S: FloatArray,
        ids: Sequence[str] | None,
    ) -> BlockWeights:
        """``V`` and ``W`` at ``S`` from the packed covariances of both epochs (6, n)."""
        V = packed.congruence(S, source_rows)
        V += target_rows
        W = inverse_spd_rows(V, ids=ids, context="estimate_similarity: ")
        return cls(V, W, source_rows, target_rows, S)

    @cached_property
    def blocks(self) -> FloatArray:
        """The (n, 3, 3) diagonal blocks of ``V``."""
        return packed.unpack(self.cov_rows)

    @cached_property
    def inv(self) -> FloatArray:
        """The (n, 3, 3) blocks of ``W = V^-1``."""
        return packed.unpack(self.inv_rows)

    def scaled_blocks(self, factor: float) -> FloatArray:
        """The (n, 3, 3) blocks of ``factor V`` (scaled on the packed rows)."""
        return packed.unpack(factor * self.cov_rows)

    def solve(self, x: FloatArray) -> FloatArray:
        """``V^-1 x`` for ``x`` (n, 3) or (n, 3, k)."""
        if x.ndim == 2:
            return packed.times_vectors(self.inv_rows, x)
        return np.einsum("nij,nj...->ni...", self.inv, x)

    def normal(self, design: Design) -> FloatArray:
        """``A^T W A`` (7, 7) (:func:`block_normal` of ``W``)."""
        return block_normal(self.inv_rows, design)

    def covariance_normal(self, design: Design) -> FloatArray:
        """``A^T V A`` (7, 7), the middle of a sandwich covariance."""
        return block_normal(self.cov_rows, design)

    def times(self, A: FloatArray) -> FloatArray:
        """``V A`` (n, 3, k) for ``A`` (n, 3, k)."""
        return self.blocks @ A

    def source_gain(self, u: FloatArray) -> FloatArray:
        """``(Sigma S~^T - C) u`` (n, 3), as ``Sigma_a (S^T u_a)``."""
        return packed.times_vectors(self.source_rows, u @ self.S)

    def target_gain(self, u: FloatArray) -> FloatArray:
        """``(Sigma' - C^T S~^T) u`` (n, 3)."""
        return packed.times_vectors(self.target_rows, u)


class FactorCache:
    """The lower Cholesky factor of the last ``V(S)`` factorised and the ``S0`` it is of.

    One per iteration, passed from each state's weights to the next (a plain mutable
    object: neither the problem nor the weights, which are frozen, hold a cache).
    """

    __slots__ = ("L", "S0")

    def __init__(self) -> None:
        self.L: FloatArray | None = None
        self.S0: FloatArray | None = None

    def factor(
        self, V: CombinedCovariance, S: FloatArray, *, refresh: bool = False
    ) -> tuple[FloatArray, FloatArray]:
        """The factor and its ``S0``: the kept one, or ``V``'s at ``S`` when there is none
        yet or ``refresh``."""
        if refresh or self.L is None or self.S0 is None:
            self.L, self.S0 = V.factor(S), S.copy()
        return self.L, self.S0


@dataclass(frozen=True)
class FullWeights:
    """``V(S)`` with cross-station and cross-epoch correlations, as an operator."""

    full_cov: CombinedCovariance
    S: FloatArray
    cache: FactorCache
    full: bool = True

    @classmethod
    def at(cls, full_cov: CombinedCovariance, S: FloatArray, cache: FactorCache) -> FullWeights:
        cache.factor(full_cov, S)  # the first call factorises (and finds an indefinite V)
        return cls(full_cov, S, cache)

    @property
    def blocks(self) -> FloatArray:
        return self.full_cov.blocks(self.S)

    def scaled_blocks(self, factor: float) -> FloatArray:
        """The (n, 3, 3) diagonal blocks of ``factor V``."""
        return factor * self.blocks

    def _solve(self, b: FloatArray) -> FloatArray:
        """``V(S)^-1 b`` for ``b`` (3n, k): refinement on the factor at ``S0``.

        Each step shrinks the error by about ``|V0^-1 (V - V0)|``; the refinement ends
        at rounding level (a step below :data:`REFINE_RTOL`, or one that no longer
        halves the last: the floor that the conditioning of ``V`` sets). A second step
        that shrinks the first by less than :data:`SLOW_CONTRACTION` means ``S`` has
        moved far from ``S0``: ``V`` is factorised again at ``S``.
        """
        for attempt in range(2):
            L, S0 = self.cache.factor(self.full_cov, self.S, refresh=attempt > 0)
            x = scipy.linalg.cho_solve((L, True), b, check_finite=False)
            if np.array_equal(S0, self.S):
                return x  # the factor is of this V: nothing to refine
            sizes: list[float] = []
            for _ in range(REFINE_MAX_STEPS):
                dx = scipy.linalg.cho_solve(
                    (L, True), b - self.full_cov.matvec(self.S, x), check_finite=False
                )
                x += dx
                sizes.append(float(np.abs(dx).max()))
                if sizes[-1] <= REFINE_RTOL * float(np.abs(x).max()):
                    return x
                if len(sizes) >= 2 and sizes[-1] > 0.5 * sizes[-2]:
                    if len(sizes) == 2 and sizes[1] > SLOW_CONTRACTION * sizes[0]:
                        break  # S far from S0: factorise at S
                    return x  # at the rounding floor
        return x

    def solve(self, x: FloatArray) -> FloatArray:
        """``V^-1 x`` for ``x`` (n, 3) or (n, 3, k)."""
        flat = x.reshape(x.shape[0] * 3, -1)
        return self._solve(flat).reshape(x.shape)

    def normal(self, design: Design) -> FloatArray:
        """``A^T V^-1 A`` (7, 7), symmetrised."""
        flat = design.dense().reshape(-1, 7)
        N = flat.T @ self._solve(flat)
        return 0.5 * (N + N.T)

    def covariance_normal(self, design: Design) -> FloatArray:
        """``A^T V A`` (7, 7), the middle of a sandwich covariance."""
        flat = design.dense().reshape(-1, 7)
        return flat.T @ self.full_cov.matvec(self.S, flat)

    def times(self, A: FloatArray) -> FloatArray:
        """``V A`` (n, 3, k) for ``A`` (n, 3, k)."""
        return self.full_cov.matvec(self.S, A.reshape(A.shape[0] * 3, -1)).reshape(A.shape)

    def source_gain(self, u: FloatArray) -> FloatArray:
        """``(Sigma S~^T - C) u`` (n, 3), conditioned units."""
        f, n = self.full_cov, u.shape[0]
        y = f.source @ per_station(self.S.T, u).reshape(-1)
        if f.cross is not None:
            y -= f.cross @ u.reshape(-1)
        return f.scale * y.reshape(n, 3)

    def target_gain(self, u: FloatArray) -> FloatArray:
        """``(Sigma' - C^T S~^T) u`` (n, 3), conditioned units."""
        f, n = self.full_cov, u.shape[0]
        y = f.target @ u.reshape(-1)
        if f.cross is not None:
            y -= f.cross.T @ per_station(self.S.T, u).reshape(-1)
        return f.scale * y.reshape(n, 3)


Weights = BlockWeights | FullWeights
