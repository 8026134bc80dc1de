"""The texts of an analysis's decisions (its ``history``), one place for the single and the
batched analysis."""

from __future__ import annotations

from geodesy.deformation.station_tests import MIN_STATIONS
from geodesy.deformation.statistics import GlobalTest

UNDECIDABLE = "the global test fails on the final stable set: undecidable."
"""The last decision of an analysis whose final stable set fails the global test."""


def describe_test(gt: GlobalTest, n: int) -> str:
    """The decision line of a global test ``gt`` of ``n`` stations."""
    verdict = "passes" if gt.passed else "fails"
    return (
        f"{n} stations: global test {gt.distribution} = {gt.statistic:.3f}, "
        f"p = {gt.p_value:.3g} {verdict} (alpha {gt.alpha:g})"
    )


def excluded(station: str, p_value: float) -> str:
    """The decision of an exclusion round that takes ``station`` out."""
    return f"exclude {station} (station test p = {p_value:.3g}, the smallest)."


def cannot_exclude(station: str) -> str:
    """The decision of an exclusion round that would leave too few stations."""
    return (
        f"cannot exclude {station}: fewer than {MIN_STATIONS} non-collinear stations would "
        "remain; the network cannot be decided."
    )
