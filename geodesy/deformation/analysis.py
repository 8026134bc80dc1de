"""Deformation analysis of two epochs: which stations did not follow the network's similarity.

:func:`analyze_deformation` fits the similarity to all stations, then searches the stable
set (congruence analysis) as ``detection`` says: ``"exclusion"`` (default), ``"robust"``,
``"combinatorial"`` or ``"none"`` (every station kept and tested), each described in
:mod:`geodesy.deformation.detection`; the station tests are those of
:mod:`geodesy.deformation.statistics`, the result that of :mod:`.results`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from geodesy.checks import validate_points
from geodesy.covariance import epoch_covariances
from geodesy.deformation.context import CONTEXT, FitContext
from geodesy.deformation.detection import STRATEGIES
from geodesy.deformation.results import DeformationResult
from geodesy.exceptions import InputShapeError
from geodesy.options import (
    AnalysisOptions,
    Covariance,
    Detection,
    Initial,
    Method,
    TransformModel,
    Uncertainty,
    resolve,
)

_DEFAULT = AnalysisOptions()


def analyze_deformation(
    source: ArrayLike,
    target: ArrayLike,
    source_cov: ArrayLike,
    target_cov: ArrayLike,
    *,
    cross_cov: ArrayLike | None = None,
    options: AnalysisOptions | None = None,
    ids: Sequence[str] | None = None,
    alpha: float = _DEFAULT.alpha,
    power: float = _DEFAULT.power,
    detection: Detection = _DEFAULT.detection,
    method: Method = _DEFAULT.method,
    model: TransformModel = _DEFAULT.model,
    initial: Initial = _DEFAULT.initial,
    tol: float = _DEFAULT.tol,
    max_iter: int = _DEFAULT.max_iter,
    conditioning: bool = _DEFAULT.conditioning,
    centre: ArrayLike | None = _DEFAULT.centre,
    uncertainty: Uncertainty = _DEFAULT.uncertainty,
    covariance: Covariance = _DEFAULT.covariance,
    variance_known: bool = _DEFAULT.variance_known,
    prior_variance: float = _DEFAULT.prior_variance,
    prior_dof: float | None = _DEFAULT.prior_dof,
) -> DeformationResult:
    """Find the stations that moved relative to the rest of the network.

    Parameters
    ----------
    source, target : (n, 3) array_like
        ECEF coordinates of epoch 1 ("from") and epoch 2 ("to"), m.
    source_cov, target_cov : (n, 3, 3) or (3n, 3n) array_like
        Covariances, m^2: per-station blocks or the full matrix of the epoch in station
        order (as :func:`geodesy.estimate_similarity` takes them).
    cross_cov : (3n, 3n) array_like, optional
        ``Cov(source noise, target noise)``, m^2, for epochs of one adjustment.
    options : AnalysisOptions, optional
        All the options below as one object (:mod:`geodesy.options` documents
        each); give either ``options`` or the keywords.
    ids : sequence of str, optional
        Station ids (default ``"0"``, ``"1"``, ...).
    alpha : float
        Significance level of every test (global and per station).
    power : float
        Power for the minimal detectable displacements.
    detection : {"exclusion", "robust", "combinatorial", "none"}
        Stable-point search (see the module docstring); ``"none"`` fits all stations.
    method, model, initial, tol, max_iter, conditioning, centre, uncertainty, covariance
        The estimation options (:class:`geodesy.EstimationOptions`), used by
        every fit of the search and by the final one. With full covariances
        (``covariance="full"``) every subset of stations takes the sub-matrices, the
        station tests use the full ``V^-1`` and ``Q_e``
        (:meth:`~geodesy.deformation.context.FitContext.station_tests`) and a station
        outside the fit is judged on its displacement conditional on the fitted
        stations' residuals.
    variance_known : bool
        True: covariances are absolute, chi^2 tests. False: relative, F tests
        with the a-priori variance factor ``prior_variance`` and its ``prior_dof``
        (``None``: infinite).

    Returns
    -------
    DeformationResult

    Raises
    ------
    DegenerateGeometryError
        Fewer than 3 usable stations.
    OptionError
        An option outside its choices or bounds, or both ``options`` and keywords.

    See Also
    --------
    estimate_similarity
        The similarity alone.
    analyze_deformation_batch
        Many epochs of the same stations at once.
    geodesy.pair_epochs
        Two station files matched by station id.
    """
    # the keywords are this function's parameters: the options are built from them (and
    # validated) in one place, geodesy.options
    opts = resolve(options, AnalysisOptions.from_mapping(locals()), "analyze_deformation")
    src = np.asarray(source, dtype=float)
    tgt = np.asarray(target, dtype=float)
    n = src.shape[0] if src.ndim == 2 else 0
    names = tuple(ids) if ids is not None else tuple(str(i) for i in range(n))
    if len(names) != n or len(set(names)) != n:
        raise InputShapeError(f"{CONTEXT}ids must be unique, one per station.")
    covs = epoch_covariances(
        source_cov,
        target_cov,
        cross_cov,
        n,
        mode=opts.covariance,
        ids=names,
        context=CONTEXT,
    )
    src, tgt = validate_points(src, tgt, names, CONTEXT)
    ctx = FitContext(src, tgt, covs, names, opts, opts.estimation)
    fit_all = ctx.fit(np.ones(n, dtype=bool))  # raises for < 3 stations, collinear, ...
    stable, history, decided = STRATEGIES[opts.detection](ctx, fit_all)
    return ctx.result(stable, history, decided)
