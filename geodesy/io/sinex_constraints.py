"""Removing the a-priori constraints of a SINEX solution (loosening its datum).

A network solution fixes its datum with pseudo-observations: the a-priori values
``x_apr`` of some parameters with weight ``P = Q_apr^-1``. With ``N, b`` the normal
equations of the data alone, linearised at ``x_apr``, the file holds

    Q_c = (N + P)^-1,    x_c = x_apr + Q_c b        (MATRIX_ESTIMATE, ESTIMATE)

and ``x_apr``, ``Q_apr`` (SOLUTION/APRIORI, MATRIX_APRIORI), so that the
constraints "can be removed whenever required" (SINEX 1.00, introduction; the
formulas of its Appendix II). The solution of the data alone is

    N = Q_c^-1 - P,    x_f = x_apr + N^-1 Q_c^-1 (x_c - x_apr),    Q_f = N^-1.

Two solutions constrained to different stations or to different a-priori values
(the two weekly solutions in ``data/sinex/``: KOSG, MADR and WETT at 0.1 mm in one,
KOSG, MADR, TROM and WTZR in the other, MADR's a-priori X 38 mm apart) are
distorted differently by their constraints; a similarity absorbs a datum, not
a distortion, so a deformation analysis compares them after removal. The free
solution keeps whatever datum the data define (in GPS, the orbits' frame): its
weakest directions are the network's translation and rotation, which the
similarity estimates.

Precision: ``x_f - x_c = N^-1 P (x_c - x_apr)``, so the rounding of the printed
``x_c`` and ``x_apr`` is amplified by ``N^-1 P``, the ratio of a constraint's weight
to the data's along the constrained directions (0.1 mm constraints on coordinates
the data determine to 5 mm: about 2500; for values printed to 1e-7 m, about 0.1 mm
in the free coordinates, mostly along the weak datum directions).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np
import scipy.linalg

from geodesy._typing import FloatArray
from geodesy.io._common import file_error
from geodesy.io.sinex import SinexSolution, covariance_of_correlations

SinexConstraints = Literal["keep", "remove"]
"""What a reader does with a SINEX solution's a-priori constraints."""
SINEX_CONSTRAINTS: tuple[SinexConstraints, ...] = ("keep", "remove")
DETERMINED_RTOL = 1e-9
"""Smallest eigenvalue of the free normal matrix, relative to the largest constraint
weight, below which the data are taken not to determine the parameters (the printed
matrices carry 15 significant digits; the weakest real direction of the pair in
``data/sinex/`` is 1e-5 of it)."""


def remove_constraints(solution: SinexSolution) -> SinexSolution:
    """The solution of the data alone: estimates and covariance without the constraints.

    Parameters
    ----------
    solution : SinexSolution
        A solution read by :func:`geodesy.io.read_sinex` with its MATRIX_ESTIMATE,
        SOLUTION/APRIORI and SOLUTION/MATRIX_APRIORI blocks.

    Returns
    -------
    SinexSolution
        ``estimates`` with the free values ``x_f`` (m, m/y) and standard deviations
        ``sqrt(diag Q_f)``, constraint code ``2``; ``covariance`` ``Q_f`` (the
        units of the estimates squared); no a-priori matrix; a warning that says
        which sites were constrained. A solution without constraints (no
        MATRIX_APRIORI and no constraint code 0 or 1) comes back with only that
        warning added.

    Raises
    ------
    StationFileError
        No MATRIX_ESTIMATE; constrained parameters without MATRIX_APRIORI or
        SOLUTION/APRIORI; APRIORI lines that do not match the ESTIMATE lines; an
        a-priori covariance that is not positive definite; or a normal matrix of
        the data alone that is not positive definite (the data do not determine
        every parameter without the constraints: keep them).
    """
    path = solution.path
    Q_c = solution.covariance
    if Q_c is None:
        raise file_error(
            path, "no SOLUTION/MATRIX_ESTIMATE: there is no covariance to remove constraints from."
        )
    estimates = solution.estimates
    coded = [e for e in estimates if e.constraint in ("0", "1")]
    if solution.apriori_matrix is None:
        if coded:
            raise file_error(
                path,
                f"{len(coded)} estimates carry constraint code 0 or 1 but the file has no "
                "SOLUTION/MATRIX_APRIORI: the constraints cannot be removed.",
                line=coded[0].line,
                block="SOLUTION/ESTIMATE",
                field="S",
            )
        return replace(
            solution, warnings=(*solution.warnings, "no a-priori constraints to remove.")
        )
    x_apr = _apriori_values(solution)
    P, constrained = _constraint_weights(solution)
    factor = scipy.linalg.cho_factor(Q_c, lower=True)  # Q_c is positive definite: validated
    N_c = scipy.linalg.cho_solve(factor, np.eye(len(Q_c)))
    N = N_c - P
    N = 0.5 * (N + N.T)
    # The subtraction cancels the constraints' weight; what the data alone leave below
    # DETERMINED_RTOL of it is rounding of the printed matrix, not information.
    weakest = scipy.linalg.eigh(N, eigvals_only=True, subset_by_index=[0, 0])[0]
    if not weakest > DETERMINED_RTOL * np.abs(P).max():
        raise file_error(
            path,
            "without its a-priori constraints the normal matrix is singular (smallest "
            f"eigenvalue {weakest:.3g} against constraint weights up to {np.abs(P).max():.3g}): "
            "the data alone do not determine every parameter; keep the constraints.",
            block="SOLUTION/MATRIX_APRIORI",
        )
    free = scipy.linalg.cho_factor(N, lower=True)
    x_c = np.array([e.value for e in estimates])
    x_f = x_apr + scipy.linalg.cho_solve(free, scipy.linalg.cho_solve(factor, x_c - x_apr))
    Q_f = scipy.linalg.cho_solve(free, np.eye(len(N)))
    Q_f = 0.5 * (Q_f + Q_f.T)
    sd = np.sqrt(np.diag(Q_f))
    freed = tuple(
        replace(e, value=float(x_f[i]), std_dev=float(sd[i]), constraint="2")
        for i, e in enumerate(estimates)
    )
    sites = sorted({estimates[i].code for i in np.flatnonzero(constrained)})
    note = (
        f"a-priori constraints on {int(constrained.sum())} parameters "
        f"({', '.join(sites)}) removed: the solution of the data alone."
    )
    return replace(
        solution,
        estimates=freed,
        covariance=Q_f,
        apriori_matrix=None,
        apriori_form=None,
        warnings=(*solution.warnings, note),
    )


def _apriori_values(solution: SinexSolution) -> FloatArray:
    """SOLUTION/APRIORI values in ESTIMATE order, checked parameter by parameter."""
    path = solution.path
    apriori = solution.apriori
    if not apriori:
        raise file_error(path, "no SOLUTION/APRIORI block: the constraints cannot be removed.")
    for e, a in zip(solution.estimates, apriori, strict=False):
        if (e.type, e.code, e.pt, e.soln) != (a.type, a.code, a.pt, a.soln):
            raise file_error(
                path,
                f"APRIORI INDEX {a.index} is {a.type} {a.code} {a.pt} {a.soln}, ESTIMATE "
                f"INDEX {e.index} (line {e.line}) is {e.type} {e.code} {e.pt} {e.soln}.",
                line=a.line,
                block="SOLUTION/APRIORI",
                field="TYPE",
            )
    if len(apriori) != len(solution.estimates):
        raise file_error(
            path,
            f"SOLUTION/APRIORI has {len(apriori)} parameters, SOLUTION/ESTIMATE "
            f"{len(solution.estimates)}.",
            block="SOLUTION/APRIORI",
        )
    return np.array([a.value for a in apriori])


def _constraint_weights(solution: SinexSolution) -> tuple[FloatArray, np.ndarray]:
    """``P`` (p, p), the weight of the constraints, and the mask of constrained parameters."""
    M = solution.apriori_matrix
    assert M is not None
    kind = (solution.apriori_form or "L COVA").split()[1]
    constrained = np.any(M != 0.0, axis=1)
    if kind == "INFO":
        return M, constrained
    if kind == "CORR":
        M = covariance_of_correlations(M)
    P = np.zeros_like(M)
    sub = np.ix_(constrained, constrained)
    try:
        factor = scipy.linalg.cho_factor(M[sub], lower=True)
    except np.linalg.LinAlgError:
        raise file_error(
            solution.path,
            "the a-priori covariance of the constrained parameters is not positive definite.",
            block="SOLUTION/MATRIX_APRIORI",
        ) from None
    P[sub] = scipy.linalg.cho_solve(factor, np.eye(int(constrained.sum())))
    return P, constrained
