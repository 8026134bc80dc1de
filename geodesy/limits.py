"""Bounds on the input that every module checks against (a leaf: it imports nothing)."""

from __future__ import annotations

MAX_COORDINATE = 1e12
"""Largest accepted coordinate magnitude (input units: 1e12 m is 150,000 Earth radii). Beyond
it squares and products of coordinates lose the range the estimators need."""
