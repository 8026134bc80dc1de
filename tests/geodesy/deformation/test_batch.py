"""analyze_deformation_batch against a loop of analyze_deformation."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from geodesy import AnalysisOptions, analyze_deformation, analyze_deformation_batch
from geodesy.covariance import block_diagonal
from geodesy.deformation import DeformationResult
from geodesy.deformation.batch import DeformationBatch
from geodesy.exceptions import GeodesyError, InputShapeError, OptionError
from geodesy.pairing import analyze_pairs, pair_epochs, stack_pairs
from geodesy.samples import synthetic_monitoring_epochs
from geodesy.similarity import batch as similarity_batch
from tests.networks import regional_batch


def _monitoring_stack(count: int, stations: int = 12):
    """Epochs of the synthetic slope network against its first day: the creeping and the
    stepping station move out of the stable set as the days go by."""
    epochs = synthetic_monitoring_epochs(360, stations)
    pairs = [pair_epochs(epochs[0], e) for e in epochs[1 :: 360 // count][:count]]
    return stack_pairs(pairs), pairs[0].source.ids


def _assert_equal_to_the_loop(batch: DeformationBatch, args, ids, options) -> None:
    src, tgt, cs, ct = args
    for b in range(src.shape[0]):
        try:
            ref = analyze_deformation(src[b], tgt[b], cs[b], ct[b], ids=ids, options=options)
        except GeodesyError as err:
            assert batch.errors[b] is not None, (b, err)
            with pytest.raises(type(err)):
                batch.result(b)
            continue
        assert batch.errors[b] is None, (b, batch.errors[b])
        # the decisions are the same, word for word
        assert batch.history[b] == ref.history
        assert bool(batch.decided[b]) == ref.decided
        assert tuple(np.array(ids)[batch.moved[b]]) == ref.moved_ids
        assert batch.axes[b] == ref.axes
        # and the figures equal to rounding
        rec = ref.stations
        gt = batch.global_test.at(b)
        assert gt.distribution == ref.global_test.distribution
        assert gt.p_value == pytest.approx(ref.global_test.p_value, rel=1e-9, abs=1e-300)
        assert gt.statistic == pytest.approx(ref.global_test.statistic, rel=1e-10)
        sim = ref.similarity
        tol = 1e-10 * (np.abs(sim.parameters) + sim.sigmas)
        assert np.all(np.abs(batch.similarity.parameters[b] - sim.parameters) <= tol)
        for name, atol in (
            ("displacement_enu_m", 1e-12),
            ("sigma_enu_m", 1e-12),
            ("motion_enu_m", 1e-12),
            ("motion_sigma_enu_m", 1e-12),
        ):
            expected = np.array([getattr(r, name) for r in rec])
            got = getattr(batch.stations, name)[b]
            np.testing.assert_allclose(got, expected, rtol=1e-9, atol=atol)
        for name in ("statistic", "p_value"):
            expected = np.array([getattr(r, name) for r in rec])
            got = getattr(batch.stations, name)[b]
            np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-300)
        assert batch.stations.significant[b].tolist() == [r.significant for r in rec]
        _assert_same_result(batch.result(b), ref)


def _assert_same_result(got, ref) -> None:
    """Every field of a DeformationResult, its similarity's and its records' alike."""
    assert (got.stable_ids, got.moved_ids, got.decided, got.history, got.axes) == (
        ref.stable_ids,
        ref.moved_ids,
        ref.decided,
        ref.history,
        ref.axes,
    )
    assert got.options == ref.options
    assert got.global_test.passed == ref.global_test.passed
    assert got.global_test.p_value == pytest.approx(ref.global_test.p_value, rel=1e-9)
    a, b = got.similarity, ref.similarity
    for name in ("iterations", "converged", "dof", "model", "method", "uncertainty"):
        assert getattr(a, name) == getattr(b, name), name
    np.testing.assert_allclose(a.cost_trace, b.cost_trace, rtol=1e-10)
    assert a.normal_matrix_condition == pytest.approx(b.normal_matrix_condition, rel=1e-8)
    for name in ("parameters", "covariance", "centroid_form_covariance", "rotation_matrix"):
        scale = np.abs(getattr(b, name)).max()
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-10 * scale)
    for name in ("residuals", "source_adjusted", "target_adjusted", "centroid_displacement"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-9)
    for name in ("combined_covariance", "residual_covariance"):
        scale = np.abs(getattr(b, name)).max()
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-10 * scale)
    for r, s in zip(got.stations, ref.stations, strict=True):
        assert (r.id, r.stable, r.moved, r.significant, r.dof) == (
            s.id,
            s.stable,
            s.moved,
            s.significant,
            s.dof,
        )
        for name in ("displacement_ecef_m", "motion_enu_m", "w_enu", "mdb_enu_m"):
            np.testing.assert_allclose(getattr(r, name), getattr(s, name), rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(r.redundancy_enu, s.redundancy_enu, rtol=1e-8, atol=1e-12)
        for name in ("covariance_enu_m2", "motion_covariance_enu_m2"):
            np.testing.assert_allclose(getattr(r, name), getattr(s, name), rtol=1e-8, atol=1e-16)
        assert r.ellipse.semi_major_m == pytest.approx(s.ellipse.semi_major_m, rel=1e-8)


@pytest.mark.parametrize("detection", ["exclusion", "none"])
def test_a_monitoring_backfill_equals_the_loop(detection: str) -> None:
    args, ids = _monitoring_stack(40)
    options = AnalysisOptions(alpha=0.001, detection=detection)
    batch = analyze_deformation_batch(*args, ids=ids, options=options)
    assert len(batch) == 40 and batch.ok.all()
    if detection == "exclusion":  # the epochs after the step lose both moving stations
        assert batch.moved[-5:, [3, 7]].all() and not batch.moved[:5].any()
    else:
        assert not batch.moved.any() and not batch.decided[-5:].any()
    _assert_equal_to_the_loop(batch, args, ids, options)


@pytest.mark.parametrize(
    "options",
    [
        AnalysisOptions(model="rigid", alpha=0.05),
        AnalysisOptions(model="translation", alpha=0.05),
        AnalysisOptions(method="gauss_helmert", alpha=0.2),
        AnalysisOptions(method="gauss_newton", power=0.9),
        AnalysisOptions(variance_known=False, prior_dof=30, alpha=0.1),
        AnalysisOptions(variance_known=False, alpha=0.1),
    ],
    ids=["rigid", "translation", "gauss-helmert", "gauss-newton", "F-test", "F-infinite"],
)
def test_options_equal_the_loop(options: AnalysisOptions) -> None:
    rng = np.random.default_rng(11)
    src, tgt, cs, ct = regional_batch(rng, 12, 8)
    tgt[:4, 2] += 0.05  # a moved station in a third of the epochs
    tgt[4:6, [1, 5]] -= 0.04
    ids = tuple(f"P{k}" for k in range(8))
    batch = analyze_deformation_batch(src, tgt, cs, ct, ids=ids, options=options)
    assert batch.ok.all()
    _assert_equal_to_the_loop(batch, (src, tgt, cs, ct), ids, options)


def test_an_epoch_that_cannot_be_decided() -> None:
    """Four stations, two of them far off: the search stops at 4 - 1 = 3 stations, where
    the global test still fails; the wording and the outcome are the single analysis's."""
    rng = np.random.default_rng(5)
    src, tgt, cs, ct = regional_batch(rng, 3, 4)
    tgt[0, 0] += 1.0
    tgt[0, 1] -= 1.0
    ids = ("A", "B", "C", "D")
    options = AnalysisOptions(alpha=0.05)
    batch = analyze_deformation_batch(src, tgt, cs, ct, ids=ids, options=options)
    assert not batch.decided[0] and batch.decided[1:].all()
    assert batch.history[0][-1].startswith("cannot exclude")
    _assert_equal_to_the_loop(batch, (src, tgt, cs, ct), ids, options)


def test_a_bad_epoch_leaves_the_others_alone() -> None:
    src, tgt, cs, ct = regional_batch(np.random.default_rng(6), 5, 6)
    tgt[1, 2] = np.nan
    cs[3, 4] = -cs[3, 4]  # not positive definite
    ids = tuple("ABCDEF")
    batch = analyze_deformation_batch(src, tgt, cs, ct, ids=ids)
    assert batch.ok.tolist() == [True, False, True, False, True]
    assert "NaN" in (batch.errors[1] or "")
    assert np.isnan(batch.similarity.parameters[[1, 3]]).all()
    _assert_equal_to_the_loop(batch, (src, tgt, cs, ct), ids, AnalysisOptions())


def test_chunks_do_not_change_the_result(monkeypatch: pytest.MonkeyPatch) -> None:
    args, ids = _monitoring_stack(12)
    options = AnalysisOptions(alpha=0.001)
    whole = analyze_deformation_batch(*args, ids=ids, options=options)
    monkeypatch.setattr(similarity_batch, "CHUNK_STATIONS", 5 * len(ids))  # 5 epochs a chunk
    parts = analyze_deformation_batch(*args, ids=ids, options=options)
    assert parts.history == whole.history
    np.testing.assert_array_equal(parts.stable, whole.stable)
    np.testing.assert_allclose(
        parts.stations.motion_enu_m, whole.stations.motion_enu_m, rtol=1e-12, atol=1e-15
    )
    np.testing.assert_allclose(parts.global_test.p_value, whole.global_test.p_value, rtol=1e-12)


def test_what_the_batch_refuses() -> None:
    src, tgt, cs, ct = regional_batch(np.random.default_rng(7), 2, 5)
    for options in (
        AnalysisOptions(detection="robust"),
        AnalysisOptions(detection="combinatorial"),
        AnalysisOptions(method="isotropic"),
        AnalysisOptions(conditioning=False),
    ):
        with pytest.raises(OptionError, match="analyze_deformation_batch"):
            analyze_deformation_batch(src, tgt, cs, ct, options=options)
    with pytest.raises(InputShapeError, match="unique"):
        analyze_deformation_batch(src, tgt, cs, ct, ids=("A", "A", "B", "C", "D"))
    with pytest.raises(InputShapeError, match=r"\(2, 5, 3, 3\)"):
        analyze_deformation_batch(src, tgt, cs[:, :4], ct)


def test_analyze_pairs_groups_by_stations() -> None:
    """A chunk of a backfill: pairs of two station sets go as two batches, a pair whose
    covariance has correlations and a pair that fails go alone; each outcome is that of
    the pair's own analysis."""
    epochs = synthetic_monitoring_epochs(300, 10)
    reference = epochs[0]
    fewer = tuple(s for s in reference.ids if s != "S05")
    pairs = [pair_epochs(reference, e) for e in epochs[150:154]]
    pairs += [pair_epochs(reference.subset(fewer), e) for e in epochs[250:253]]
    correlated = epochs[260]
    full = block_diagonal(correlated.cov)
    full[0, 3] = full[3, 0] = 0.3 * np.sqrt(full[0, 0] * full[3, 3])  # S00 x with S01 x
    pairs.append(pair_epochs(reference, replace(correlated, full_cov=full)))
    line = reference.subset(fewer[:3])  # three stations on a line: no rotation about it
    line = replace(line, xyz=line.xyz[0] + np.outer([0.0, 1.0, 2.0], [100.0, 50.0, 20.0]))
    pairs += [pair_epochs(line, line), pair_epochs(line, line)]
    options = AnalysisOptions(alpha=0.001)
    outcomes = analyze_pairs(pairs, options)
    assert len(outcomes) == len(pairs)
    for pair, got in zip(pairs, outcomes, strict=True):
        try:
            ref = pair.analyze(options)
        except GeodesyError as err:
            assert isinstance(got, type(err)) and str(got) == str(err)
            continue
        assert isinstance(got, DeformationResult)
        _assert_same_result(got, ref)
    assert outcomes[7].similarity.covariance_model == "full"
    assert [isinstance(o, GeodesyError) for o in outcomes] == [False] * 8 + [True, True]
