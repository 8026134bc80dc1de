"""States that hold (geodesy.monitoring.persistence): k of m, hysteresis, run starts,
the incremental form a service uses, the false-entry arithmetic."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from geodesy.exceptions import OptionError
from geodesy.monitoring import (
    LEVELS,
    SEVERITY,
    Persistence,
    false_entry_rate,
    hold_states,
)

RAW = st.lists(
    st.sampled_from(["ok", "moved", "warning", "alarm", "no_data", "training"]), max_size=60
)
PERSISTENCE = st.integers(1, 6).flatmap(lambda m: st.tuples(st.integers(1, m), st.just(m)))


def test_one_of_one_is_the_raw_state() -> None:
    raw = ["ok", "alarm", "moved", "no_data", "warning", "ok"]
    held = hold_states(raw, Persistence(1, 1))
    assert [h.state for h in held] == raw
    assert [h.level for h in held] == ["ok", "alarm", "moved", "moved", "warning", "ok"]


def test_enter_with_k_of_m_and_leave_only_below_k() -> None:
    # 2 of 3: one alarm is not enough, two within three epochs are; it holds while two
    # of the last three still reach it
    raw = ["ok", "alarm", "ok", "ok", "alarm", "ok", "alarm", "ok", "ok", "ok"]
    held = hold_states(raw, Persistence(2, 3))
    assert [h.state for h in held] == [
        "ok", "ok", "ok", "ok", "ok", "ok", "alarm", "ok", "ok", "ok",
    ]  # fmt: skip
    assert held[6].run_start == 4  # the first of the two alarms that decided it
    assert held[7].run_start == 7  # going down: the epoch itself


def test_the_highest_level_that_k_reach_is_entered() -> None:
    raw = ["warning", "alarm", "moved", "alarm"]
    held = hold_states(raw, Persistence(3, 4))
    # at the fourth epoch: all four reach moved, three reach warning, two reach alarm
    assert [h.state for h in held] == ["ok", "ok", "moved", "warning"]
    assert held[3].run_start == 0  # the first of the three that reach warning


def test_epochs_without_a_level_keep_the_level_and_the_window() -> None:
    raw = ["alarm", "no_data", "alarm", "training", "no_model", "alarm", "ok"]
    held = hold_states(raw, Persistence(3, 3))
    assert [h.state for h in held] == [
        "ok", "no_data", "ok", "training", "no_model", "alarm", "ok",
    ]  # fmt: skip
    assert held[5].run_start == 0
    assert held[3].level == "ok" and held[6].run_start == 6


@settings(max_examples=200, deadline=None)
@given(raw=RAW, km=PERSISTENCE, data=st.data())
def test_the_incremental_form_gives_the_same_states(raw, km, data) -> None:
    """What a service does: keep the held level and the last m - 1 raw levels, and decide
    the next epoch from them alone."""
    p = Persistence(*km)
    whole = hold_states(raw, p)
    cut = data.draw(st.integers(0, len(raw)))
    history = [r for r in raw[:cut] if r in SEVERITY][-(p.of - 1) :] if p.of > 1 else []
    initial = whole[cut - 1].level if cut else "ok"
    rest = hold_states([*history, *raw[cut:]], p, initial=initial, context=len(history))
    assert [h.state for h in rest] == [h.state for h in whole[cut:]]
    assert [h.level for h in rest] == [h.level for h in whole[cut:]]


@settings(max_examples=200, deadline=None)
@given(raw=RAW, km=PERSISTENCE)
def test_a_held_level_is_reached_by_k_of_the_last_m(raw, km) -> None:
    p = Persistence(*km)
    window: list[int] = []
    for h, r in zip(hold_states(raw, p), raw, strict=True):
        if r not in SEVERITY:
            continue
        window = [*window, SEVERITY[r]][-p.of :]
        if h.level != "ok":
            assert sum(x >= SEVERITY[h.level] for x in window) >= p.epochs
        # nothing higher is reached by k of them (it would have been entered)
        higher = [lv for lv in LEVELS if SEVERITY[lv] > SEVERITY[h.level]]
        assert all(sum(x >= SEVERITY[lv] for x in window) < p.epochs for lv in higher)


def test_false_entry_rate_against_a_simulation() -> None:
    """The share of a stable station's epochs whose window holds k or more chance
    exceedances (each epoch over with probability alpha, independent)."""
    rng = np.random.default_rng(21)
    alpha, p = 0.05, Persistence(2, 4)
    raw = np.where(rng.random(200_000) < alpha, "moved", "ok").tolist()
    held = hold_states(raw, p)
    share = np.mean([h.level != "ok" for h in held])
    expected = false_entry_rate(alpha, p)  # 1 - P(0 or 1 of 4) = 0.01402
    assert expected == pytest.approx(0.014019, rel=1e-4)
    assert share == pytest.approx(expected, rel=0.08)  # 2,800 such epochs: 2 % sd


@pytest.mark.parametrize("text", ["3", "0/5", "4/3", "a/b", "3/5/7"])
def test_bad_persistence_is_refused(text: str) -> None:
    with pytest.raises(OptionError, match="persistence"):
        Persistence.parse(text)
