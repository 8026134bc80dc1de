"""The real-data case of seed 001 sec. 8 (Istanbul GPS network, Tables 2-4).

Reference values: Honda, Niitsuma, Kanatani, "Optimal computation of 3-D
similarity: Gauss-Newton vs. Gauss-Helmert", Tables 3 and 4. The seed's J uses
covariances in units of 1e-8 m^2, ours in m^2: J_seed = 1e-8 * J.
"""

from __future__ import annotations

import numpy as np
import pytest

from geodesy import ConvergenceError, SimilarityResult, estimate_similarity

J_UNIT = 1e-8  # seed J = J_UNIT * J with covariances in m^2
ITERATIVE = ("gauss_newton", "gauss_helmert", "gauss_helmert_full", "modified_gauss_helmert")

# Table 4, "optimal" column.
OPTIMAL_T_M = (-274.6708, 100.2332, 140.7879)  # printed to 4 decimals
OPTIMAL_SCALE = 1.000009  # 6 decimals
OPTIMAL_AXIS = (-0.008546834, 0.8213706, -0.5703308)  # 9, 7, 7 decimals
OPTIMAL_ANGLE_DEG = 0.002887644  # 9 decimals
OPTIMAL_J = 6.409224e-6  # 7 significant digits
# Table 4, "isotropic" column (J: the Mahalanobis J at the isotropic solution).
ISO_T_M = (-199.8604, 42.52530, 143.6579)
ISO_SCALE = 1.000004
ISO_AXIS = (-0.04950650, 0.9328528, -0.3568400)
ISO_ANGLE_DEG = 0.002242810
ISO_J = 9.242858e-6
# Table 3: J (x 1e-6) from the identity, without conditioning.
TABLE3_J0 = 13.90466081612066e-6
TABLE3_J1 = {
    "gauss_newton": 6.891471483617726e-6,
    "gauss_helmert": 6.891561230647212e-6,
    "modified_gauss_helmert": 6.891490551983246e-6,
}


def _estimate(istanbul, **kwargs) -> SimilarityResult:
    src, tgt = istanbul
    return estimate_similarity(src.xyz, tgt.xyz, src.cov, tgt.cov, ids=src.ids, **kwargs)


def _run_to_cap(istanbul, **kwargs) -> SimilarityResult:
    """Iterate with tol=0 (until the update is at rounding level, or the cap)."""
    try:
        return _estimate(istanbul, tol=0.0, **kwargs)
    except ConvergenceError as err:
        return err.result


def _assert_printed_digits(value: float, printed: float, decimals: int) -> None:
    assert round(value, decimals) == pytest.approx(printed, abs=0.1 * 10.0**-decimals)


@pytest.mark.parametrize("method", ITERATIVE)
@pytest.mark.parametrize("initial", ["identity", "isotropic"])
def test_table4_optimal_column(istanbul, method: str, initial: str) -> None:
    r = _estimate(istanbul, method=method, initial=initial)
    assert r.converged
    for value, printed in zip(r.translation, OPTIMAL_T_M, strict=True):
        _assert_printed_digits(value, printed, 4)
    _assert_printed_digits(r.scale, OPTIMAL_SCALE, 6)
    _assert_printed_digits(r.rotation_axis[1], OPTIMAL_AXIS[1], 7)
    _assert_printed_digits(r.rotation_axis[2], OPTIMAL_AXIS[2], 7)
    _assert_printed_digits(r.rotation_angle_deg, OPTIMAL_ANGLE_DEG, 9)
    assert J_UNIT * r.cost == pytest.approx(OPTIMAL_J, abs=0.5e-12)


@pytest.mark.parametrize("method", ITERATIVE)
def test_table4_axis_l1_is_reproduced_to_six_significant_digits_only(istanbul, method: str) -> None:
    """l1 = -0.008546834 is printed to 7 significant digits; we get -0.0085468407.

    The seed computed without conditioning, where the iterates of l1 scatter in
    the 7th significant digit (see test_unconditioned_l1_scatters_over_the_printed_value);
    the conditioned value is stable to 1e-12 across methods.
    """
    r = _estimate(istanbul, method=method)
    assert r.rotation_axis[0] == pytest.approx(OPTIMAL_AXIS[0], abs=1e-8)
    assert r.rotation_axis[0] == pytest.approx(-0.0085468407, abs=1e-10)


def test_unconditioned_l1_scatters_over_the_printed_value(istanbul) -> None:
    """Without conditioning, l1 after convergence moves by ~1e-8 from run to run."""
    l1 = [
        _run_to_cap(
            istanbul, method=m, initial="identity", conditioning=False, max_iter=k
        ).rotation_axis[0]
        for m in ("gauss_newton", "gauss_helmert", "modified_gauss_helmert")
        for k in range(3, 11)
    ]
    assert np.ptp(l1) > 3e-9  # the noise the seed's computation had
    assert min(l1) - 1e-9 < OPTIMAL_AXIS[0] < max(l1) + 1e-9


def test_table4_isotropic_column(istanbul) -> None:
    r = _estimate(istanbul, method="isotropic")
    for value, printed, decimals in zip(r.translation, ISO_T_M, (4, 5, 4), strict=True):
        _assert_printed_digits(value, printed, decimals)
    _assert_printed_digits(r.scale, ISO_SCALE, 6)
    for value, printed, decimals in zip(r.rotation_axis, ISO_AXIS, (8, 7, 7), strict=True):
        _assert_printed_digits(value, printed, decimals)
    _assert_printed_digits(r.rotation_angle_deg, ISO_ANGLE_DEG, 9)
    assert J_UNIT * r.cost == pytest.approx(ISO_J, abs=0.5e-12)
    assert r.iterations == 0


def test_table3_initial_cost(istanbul) -> None:
    r = _estimate(istanbul, initial="identity")
    assert J_UNIT * r.cost_trace[0] == pytest.approx(TABLE3_J0, rel=1e-14)


@pytest.mark.parametrize("method", sorted(TABLE3_J1))
def test_table3_first_iteration_without_conditioning(istanbul, method: str) -> None:
    """J after one step from the identity, raw coordinates as in the seed.

    Unconditioned, the first iterate depends on rounding: two of our own
    implementations that differ only in how the 3x3 weights are inverted gave
    values 1.4e-7 apart, and the seed's Table 3 is noisy from the 8th digit on.
    So agreement is checked to 6-7 significant digits (rel 5e-7).
    """
    r = _run_to_cap(istanbul, method=method, initial="identity", conditioning=False, max_iter=1)
    assert J_UNIT * r.cost_trace[1] == pytest.approx(TABLE3_J1[method], rel=5e-7)


@pytest.mark.parametrize("method", sorted(TABLE3_J1))
def test_table3_noise_without_conditioning(istanbul, method: str) -> None:
    """Unconditioned, J keeps changing from about the 8th digit on (seed Table 3)."""
    r = _run_to_cap(istanbul, method=method, initial="identity", conditioning=False, max_iter=10)
    tail = np.array(r.cost_trace[3:])
    spread = np.ptp(tail) / tail.mean()
    assert 1e-10 < spread < 1e-6


@pytest.mark.parametrize("method", ITERATIVE)
def test_conditioned_cost_is_stable_to_14_digits(istanbul, method: str) -> None:
    r = _run_to_cap(istanbul, method=method, initial="identity", max_iter=30)
    tail = np.array(r.cost_trace[2:])
    assert len(tail) >= 2
    assert np.ptp(tail) <= 0.5e-13 * tail.mean()


def _relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(np.subtract(a, b)) / np.linalg.norm(b))


def test_methods_agree_to_12_significant_digits(istanbul) -> None:
    """J, translation, rotation vector and scale change agree to 12 digits.

    Digits are counted on each vector (a component such as rx = -89 mas of a
    10^4 mas rotation vector cannot keep 12 digits of its own).
    """
    results = [_run_to_cap(istanbul, method=m, initial="identity", max_iter=30) for m in ITERATIVE]
    ref = results[0]
    for r in results[1:]:
        assert r.cost == pytest.approx(ref.cost, rel=1e-12)
        assert _relative_difference(r.translation, ref.translation) < 1e-12
        assert _relative_difference(r.rotation_vector_mas, ref.rotation_vector_mas) < 1e-12
        assert r.scale_change_ppb == pytest.approx(ref.scale_change_ppb, rel=1e-12)
        assert r.rotation_angle_deg == pytest.approx(ref.rotation_angle_deg, rel=1e-12)
        assert _relative_difference(r.centroid_displacement, ref.centroid_displacement) < 1e-12
