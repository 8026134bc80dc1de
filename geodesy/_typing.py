"""Array aliases shared by the package (shapes are given in each docstring)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
"""A float64 array; shape and unit are stated where it is used."""
BoolArray = NDArray[np.bool_]
"""A boolean mask, e.g. over stations."""
IntArray = NDArray[np.int64]
"""An int64 array, e.g. degrees of freedom or counts."""
