"""The wall-clock budget (geodesy.budget): it stops the iterations that would run long,
at the first step past it, and only in the context that set it."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from geodesy.budget import check_budget, time_budget
from geodesy.deformation import analyze_deformation
from geodesy.exceptions import GeodesyError, OptionError, TimeBudgetError
from geodesy.options import EstimationOptions
from geodesy.similarity import estimate_similarity, estimate_similarity_batch

RUNAWAY = {"conditioning": False, "tol": 1e-300, "max_iter": 1000, "method": "gauss_newton"}


def _pair(n: int, moved: int = 0, seed: int = 1):
    rng = np.random.default_rng(seed)
    xyz = np.array([4233187.0, 2308228.0, 4161469.0]) + rng.uniform(-5e3, 5e3, (n, 3))
    target = xyz + rng.normal(0, 0.002, xyz.shape)
    target[:moved] += rng.normal(0, 0.05, (moved, 3))
    cov = np.broadcast_to(np.eye(3) * 4e-6, (n, 3, 3))
    return xyz, target, cov


def test_a_runaway_iteration_stops_at_its_budget() -> None:
    """1,000 Gauss-Newton iterations that never meet tol 1e-300 (0.6 s here) end at 0.05 s."""
    xyz, target, cov = _pair(50)
    started = time.perf_counter()
    with pytest.raises(TimeBudgetError, match=r"time budget of 0\.05 s") as info, time_budget(0.05):
        estimate_similarity(xyz, target, cov, cov, **RUNAWAY)
    assert time.perf_counter() - started < 0.05 + 0.2
    assert isinstance(info.value, GeodesyError) and isinstance(info.value, RuntimeError)
    estimate_similarity(xyz, target, cov, cov)  # outside the budget: nothing stops


def test_the_batch_and_the_detection_check_it_too() -> None:
    xyz, target, cov = _pair(200, moved=60)
    opts = EstimationOptions(tol=1e-300, method="gauss_newton")
    with pytest.raises(TimeBudgetError), time_budget(1e-6):
        estimate_similarity_batch(xyz[None], target[None], cov[None], cov[None], options=opts)
    # the closed form does not iterate: these are the checks of the detection loops
    for detection in ("exclusion", "robust", "combinatorial"):
        n = 12 if detection == "combinatorial" else 200
        with pytest.raises(TimeBudgetError), time_budget(1e-6):
            analyze_deformation(
                xyz[:n], target[:n], cov[:n], cov[:n], detection=detection, method="isotropic"
            )


def test_a_nested_budget_only_shortens_and_each_thread_has_its_own() -> None:
    with time_budget(1e-6):
        time.sleep(1e-3)
        with time_budget(60.0), pytest.raises(TimeBudgetError, match="1e-06 s"):
            check_budget()  # the outer, sooner deadline holds inside
    check_budget()  # none after the block
    seen: list[BaseException | None] = []

    def other() -> None:
        try:
            check_budget()
            seen.append(None)
        except TimeBudgetError as err:
            seen.append(err)

    with time_budget(1e-6):
        time.sleep(1e-3)
        worker = threading.Thread(target=other)
        worker.start()
        worker.join()
    assert seen == [None]  # a thread started inside does not inherit this context's deadline


@pytest.mark.parametrize("seconds", [0.0, -1.0, float("nan")])
def test_a_budget_must_be_positive(seconds: float) -> None:
    with pytest.raises(OptionError, match="positive number of seconds"), time_budget(seconds):
        pass
