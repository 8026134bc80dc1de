"""The stable-point searches (congruence analysis) behind ``detection``, three ways
(``"none"`` keeps every station and only tests):

* ``"exclusion"`` (default): fit all stations; while the global test fails,
  remove the station with the smallest per-station p-value and refit (one at a
  time). The classical iterative data snooping of congruence analysis.
* ``"robust"``: iteratively reweighted fit (IWST-style, Huber weights on each
  station's Mahalanobis norm with threshold ``sqrt(chi^2_3(1 - alpha))``); stations
  whose weight stays below 1 and whose displacement test, relative to a fit of
  the fully weighted stations, is significant at ``alpha / n`` (Bonferroni: all n
  stations are tested) are taken as moved; the stable set is refitted and tested.
* ``"combinatorial"`` (n <= 16, at most 5000 fits): the largest subset of stations
  that passes the global test, ties broken by the smallest J; exact, with subsets
  that contain a failing triple skipped (see :func:`combinatorial`).

The search never goes below 3 stations (and never to a collinear set); when the
global test still fails there, the result says the network is undecidable.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from itertools import combinations
from math import comb

import numpy as np
from scipy import stats

from geodesy._typing import BoolArray
from geodesy.budget import check_budget
from geodesy.covariance import inverse_spd
from geodesy.deformation.context import FitContext
from geodesy.deformation.decisions import cannot_exclude, describe_test, excluded
from geodesy.deformation.station_tests import MIN_STATIONS
from geodesy.exceptions import DegenerateGeometryError, OptionError
from geodesy.options import Detection
from geodesy.similarity import SimilarityResult
from geodesy.similarity._parameters import N_PARAMETERS

COMBINATORIAL_MAX_STATIONS = 16
"""Most stations the combinatorial search takes (2^16 subsets are enumerated)."""
COMBINATORIAL_MAX_FITS = 5000
"""Most fits it does (all subsets of 12 stations are 4017): beyond, it stops with an
:class:`~geodesy.exceptions.OptionError` instead of holding a core for minutes."""
ROBUST_MAX_ITER = 50

TIE_RTOL = 1e-9
"""Station-test p-values within this relative distance of each other count as tied."""


def exclusion(ctx: FitContext, fit: SimilarityResult) -> tuple[BoolArray, list[str], bool]:
    """``"exclusion"``: from ``fit`` of all stations, take out the station with the
    smallest test p-value (the first of ties) while the global test fails."""
    mask = np.ones(len(ctx.ids), dtype=bool)
    history: list[str] = []
    while True:
        check_budget()
        gt = ctx.test(fit)
        history.append(describe_test(gt, int(mask.sum())))
        if gt.passed:
            return mask, history, True
        tests = ctx.station_tests(mask, fit).tests
        p = np.where(mask, tests.p_value, np.inf)
        # p-values equal to rounding are a tie (with 3 stations every station test is the
        # whole 2J): the first of them in input order, not whichever rounding favours
        smallest = int(np.argmin(p))  # a NaN test (no redundancy) first, as argmin gives
        tied = p <= p[smallest] * (1.0 + TIE_RTOL)
        worst = int(np.argmax(tied)) if tied.any() else smallest
        trial = mask.copy()
        trial[worst] = False
        if not ctx.usable(trial):
            history.append(cannot_exclude(ctx.ids[worst]))
            return mask, history, False
        history.append(excluded(ctx.ids[worst], p[worst]))
        mask = trial
        fit = ctx.fit(mask)


def robust(ctx: FitContext, fit_all: SimilarityResult) -> tuple[BoolArray, list[str], bool]:
    """``"robust"``: Huber reweighting, then the down-weighted stations whose test fails at
    ``alpha / n`` against the fully weighted ones (the search starts from its own
    weighted fits, not from ``fit_all``)."""
    n = len(ctx.ids)
    everything = np.ones(n, dtype=bool)
    weights = np.ones(n)
    k = float(np.sqrt(stats.chi2.ppf(1 - ctx.options.alpha, 3)))
    history = []
    iteration = 0
    for iteration in range(1, ROBUST_MAX_ITER + 1):  # noqa: B007 (reported below)
        check_budget()
        fit = ctx.fit(everything, weights)
        S = fit.scale * fit.rotation_matrix
        d = ctx.tgt - fit.transform(ctx.src)
        V = S @ ctx.covs.source @ S.T + ctx.covs.target  # per-station norms: the blocks
        norm = np.sqrt(np.einsum("ni,nij,nj->n", d, inverse_spd(V, ids=ctx.ids), d))
        new = np.minimum(1.0, k / np.maximum(norm, 1e-300))
        if np.allclose(new, weights, rtol=0, atol=1e-6):
            break
        weights = new
    history.append(
        f"robust (Huber, k = {k:.3f}) reweighting settled after {iteration} iterations; "
        f"down-weighted: {[s for s, w in zip(ctx.ids, weights, strict=True) if w < 1]}."
    )
    candidates = weights < 1.0
    mask = everything.copy()
    if candidates.any():
        core = ~candidates
        if ctx.usable(core):
            fit = ctx.fit(core)
            tests = ctx.station_tests(core, fit).tests
            level = (
                ctx.options.alpha / n
            )  # Bonferroni: every station is tested, keep the family rate
            moved = candidates & (tests.p_value < level)
            mask = ~moved
            for a in np.flatnonzero(moved):
                history.append(
                    f"exclude {ctx.ids[a]} (down-weighted, displacement test "
                    f"p = {tests.p_value[a]:.3g} < alpha/n = {level:.3g})."
                )
        else:
            history.append("the stations with full weight are too few to decide.")
            return mask, history, False
    gt = ctx.test(ctx.fit(mask))
    history.append(describe_test(gt, int(mask.sum())))
    return mask, history, gt.passed


def combinatorial(ctx: FitContext, fit_all: SimilarityResult) -> tuple[BoolArray, list[str], bool]:
    """``"combinatorial"``: the largest subset that passes the global test, ties broken
    by the smallest J.

    Exact, with pruning: the minimum J of a subset never exceeds that of a superset
    (a minimum over fewer non-negative terms; with full covariances the marginal
    Mahalanobis norm of a sub-vector is at most the joint one, the Schur complement
    being positive), so a triple whose 2J already exceeds the critical value at some
    size rules out every subset of that size that contains it. The sizes near n are
    searched directly; before the first size with at least C(n, 3) subsets the
    triples are fitted, and from then on a subset is fitted only when none of its
    triples rules it out.
    """
    n = len(ctx.ids)
    if n > COMBINATORIAL_MAX_STATIONS:
        raise OptionError(
            f"detection: the combinatorial search is limited to "
            f"{COMBINATORIAL_MAX_STATIONS} stations (got {n}); use 'exclusion' or 'robust'."
        )
    n_params = N_PARAMETERS[ctx.options.model]
    count = 0

    def fitted(subset: tuple[int, ...]) -> SimilarityResult | None:
        nonlocal count
        mask = np.zeros(n, dtype=bool)
        mask[list(subset)] = True
        if not ctx.usable(mask):
            return None
        if count >= COMBINATORIAL_MAX_FITS:
            raise OptionError(
                f"detection: the combinatorial search of {n} stations needs more than "
                f"{COMBINATORIAL_MAX_FITS} fits here (no large subset is congruent); "
                "use 'exclusion' or 'robust'."
            )
        count += 1
        try:
            return ctx.fit(mask)
        except DegenerateGeometryError:
            return None

    triple_fits: dict[int, SimilarityResult] = {}  # bitmask -> fit, once the whole set fails
    history = []
    for size in range(n, MIN_STATIONS - 1, -1):
        # the triples cost C(n, 3) fits: worth it once a size has as many subsets
        if not triple_fits and comb(n, size) >= comb(n, MIN_STATIONS):
            triple_fits = {
                sum(1 << a for a in t): fit
                for t in combinations(range(n), MIN_STATIONS)
                if (fit := fitted(t)) is not None
            }
        limit = ctx.critical_two_j(3 * size - n_params)
        ruling = [bits for bits, fit in triple_fits.items() if 2 * fit.cost > limit]
        best: tuple[float, tuple[int, ...]] | None = None
        passing = ruled_out = 0
        for subset in combinations(range(n), size):
            check_budget()
            bits = sum(1 << a for a in subset)
            if any(t & bits == t for t in ruling):
                ruled_out += 1
                continue
            fit = triple_fits.get(bits) if size == MIN_STATIONS else fitted(subset)
            if fit is not None and ctx.test(fit).passed:
                passing += 1
                if best is None or fit.cost < best[0]:
                    best = (fit.cost, subset)
        pruned = f" ({ruled_out} ruled out by a triple)" if ruled_out else ""
        if best is not None:
            history.append(
                f"{passing} subsets of {size} stations pass the global test{pruned}; the "
                f"one with the smallest J is taken ({count} fits in all)."
            )
            mask = np.zeros(n, dtype=bool)
            mask[list(best[1])] = True
            return mask, history, True
        history.append(f"no subset of {size} stations passes the global test{pruned}.")
    history.append("no subset of 3 or more stations passes: the network cannot be decided.")
    return np.ones(n, dtype=bool), history, False


def keep_all(ctx: FitContext, fit: SimilarityResult) -> tuple[BoolArray, list[str], bool]:
    """``"none"``: every station stays; the global test of ``fit`` (of all) is reported."""
    n = len(ctx.ids)
    return np.ones(n, dtype=bool), [describe_test(ctx.test(fit), n)], True


Strategy = Callable[[FitContext, SimilarityResult], tuple[BoolArray, list[str], bool]]
"""A search: from the context and the fit of all stations to (stable mask, decisions,
decided)."""

STRATEGIES: Mapping[Detection, Strategy] = {
    "exclusion": exclusion,
    "robust": robust,
    "combinatorial": combinatorial,
    "none": keep_all,
}
"""The search of each ``detection`` (:data:`geodesy.options.DETECTIONS`)."""
