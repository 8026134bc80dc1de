"""The two-camera scene the triangulation tests share: a grid of points on a plane."""

from __future__ import annotations

import numpy as np

from geodesy.photogrammetry.cameras import look_at

NORMAL = np.array([-0.5, 0.0, 1.0]) / np.sqrt(1.25)  # the plane z = 0.5 x + 1
DISTANCE = 1.0 / np.sqrt(1.25)


def scene():
    """Two cameras 10 m from an 11 x 11 grid on the plane ``z = 0.5 x + 1``."""
    cam1 = look_at([-1.0, 0.0, -10.0], [0.0, 0.0, 0.0], 600.0)
    cam2 = look_at([1.5, 0.3, -10.0], [0.0, 0.0, 0.0], 700.0)
    g = np.stack(np.meshgrid(np.linspace(-2, 2, 11), np.linspace(-2, 2, 11)), -1).reshape(-1, 2)
    X = np.column_stack([g, 0.5 * g[:, 0] + 1.0])  # 11 x 11 grid on the plane
    return cam1, cam2, X
