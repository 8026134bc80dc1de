"""The full (3n + 7) Gauss-Helmert system of eq. (34) and the reduced eq. (37) agree."""

from __future__ import annotations

import numpy as np
import pytest

from geodesy import ConvergenceError, estimate_similarity
from tests.networks import make_network, perturb


def _trace(src, tgt, cs, ct, method, **kwargs):
    try:
        return estimate_similarity(src, tgt, cs, ct, method=method, tol=0.0, **kwargs)
    except ConvergenceError as err:
        return err.result


@pytest.mark.parametrize("initial", ["identity", "isotropic"])
def test_full_and_reduced_systems_give_the_same_iterates(istanbul, initial: str) -> None:
    src, tgt = istanbul
    args = (src.xyz, tgt.xyz, src.cov, tgt.cov)
    for k in range(1, 5):
        reduced = _trace(*args, "gauss_helmert", initial=initial, max_iter=k)
        full = _trace(*args, "gauss_helmert_full", initial=initial, max_iter=k)
        m = min(len(full.cost_trace), len(reduced.cost_trace))  # tol=0 may stop one early
        np.testing.assert_allclose(full.cost_trace[:m], reduced.cost_trace[:m], rtol=1e-12)
        sig = reduced.sigmas
        assert np.all(np.abs(full.parameters - reduced.parameters) <= 1e-9 * sig)


def test_full_and_reduced_agree_on_a_large_motion() -> None:
    """A 26-degree rotation about the geocentre moves the network by ~2900 km.

    The coordinates then fix J to ~9 significant digits only (estimates from the
    identity and from the isotropic start end 2e-9 apart), hence rtol 1e-8.
    """
    rng = np.random.default_rng(11)
    net = make_network(rng, n=15, rotvec_rad=np.array([0.2, -0.4, 0.1]), scale=1.2)
    src = perturb(rng, net.source_true, net.source_cov)
    tgt = perturb(rng, net.target_true, net.target_cov)
    for k in (1, 2, 3):
        a = _trace(
            src,
            tgt,
            net.source_cov,
            net.target_cov,
            "gauss_helmert",
            initial="identity",
            max_iter=k,
        )
        b = _trace(
            src,
            tgt,
            net.source_cov,
            net.target_cov,
            "gauss_helmert_full",
            initial="identity",
            max_iter=k,
        )
        np.testing.assert_allclose(b.cost_trace, a.cost_trace, rtol=1e-8)


def test_gauss_helmert_first_step_differs_from_modified(istanbul) -> None:
    """GH starts its true positions at the data, modified GH at eq. (42): different iterates."""
    src, tgt = istanbul
    args = (src.xyz, tgt.xyz, src.cov, tgt.cov)
    gh = _trace(*args, "gauss_helmert", initial="identity", max_iter=1)
    mgh = _trace(*args, "modified_gauss_helmert", initial="identity", max_iter=1)
    gn = _trace(*args, "gauss_newton", initial="identity", max_iter=1)
    assert len({gh.cost_trace[1], mgh.cost_trace[1], gn.cost_trace[1]}) == 3
