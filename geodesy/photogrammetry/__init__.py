"""Two-view photogrammetry of seed 000: cameras, optimal (planar) triangulation, homographies.

Seed 000: N. Yano, K. Kanatani, "Optimal planar scene triangulation", IPSJ SIG
Technical Report (CVIM).
"""

from geodesy.photogrammetry.cameras import F0, Camera
from geodesy.photogrammetry.homography import (
    decompose_homography,
    estimate_homography,
    homography_from_plane,
)
from geodesy.photogrammetry.pipeline import SceneReconstruction, triangulate_points
from geodesy.photogrammetry.triangulation import (
    Triangulation,
    triangulate,
    triangulate_planar,
)

__all__ = [
    "F0",
    "Camera",
    "SceneReconstruction",
    "Triangulation",
    "decompose_homography",
    "estimate_homography",
    "homography_from_plane",
    "triangulate",
    "triangulate_planar",
    "triangulate_points",
]
