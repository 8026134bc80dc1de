"""Reference frames, geodetic coordinates and local East/North/Up, through pyproj.

Frames are named as the files name them; :func:`normalize_frame` maps the usual
spellings onto one ITRF realisation (IGS realisations such as ``IGS14``/``IGb14``
are aligned to, and here treated as, the ITRF of the same name). Every
``pyproj.Transformer`` is built once and cached.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from typing import Literal

import numpy as np
from pyproj import Transformer

from geodesy._typing import FloatArray
from geodesy.exceptions import FrameError

GEOCENTRIC_EPSG: dict[str, int] = {
    "ITRF2020": 9988,
    "ITRF2014": 7789,
    "ITRF2008": 5332,
    "ITRF2005": 4896,
    "ITRF2000": 4919,
    "ITRF97": 4918,
    "ITRF96": 4917,
    "WGS84": 4978,
}
"""Geocentric (ECEF) EPSG code of each frame the package transforms between."""
_ALIASES = {
    "20": "ITRF2020",
    "14": "ITRF2014",
    "08": "ITRF2008",
    "05": "ITRF2005",
    "00": "ITRF2000",
}


def normalize_frame(name: str) -> str:
    """Canonical frame name: ``"IGb14"``, ``"ITRF14"``, ``"itrf2014"`` -> ``"ITRF2014"``.

    Raises
    ------
    FrameError
        The name is not one of the frames in :data:`GEOCENTRIC_EPSG`.

    Examples
    --------
    >>> normalize_frame("IGb14"), normalize_frame("ITRF20"), normalize_frame("WGS 84")
    ('ITRF2014', 'ITRF2020', 'WGS84')
    """
    key = re.sub(r"[\s_-]", "", name).upper()
    if key in GEOCENTRIC_EPSG:
        return key
    m = re.fullmatch(r"(?:ITRF|IGS|IGB)(\d{2}|\d{4})", key)
    if m:
        digits = m.group(1)
        canonical = _ALIASES.get(digits[-2:]) if len(digits) == 2 else f"ITRF{digits}"
        if canonical in GEOCENTRIC_EPSG:
            return canonical
        if digits in ("97", "96"):
            return f"ITRF{digits}"
    raise FrameError(f"unknown reference frame {name!r}; known: {sorted(GEOCENTRIC_EPSG)}.")


@cache
def _cart(ellps: str) -> Transformer:
    return Transformer.from_pipeline(
        "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
        f"+step +proj=cart +ellps={ellps}"
    )


def geodetic2ecef(
    lon_deg: FloatArray, lat_deg: FloatArray, h_m: FloatArray, *, ellps: str = "GRS80"
) -> FloatArray:
    """ECEF coordinates (n, 3), m, from longitude, latitude (degrees) and ellipsoidal height (m)."""
    x, y, z = _cart(ellps).transform(lon_deg, lat_deg, h_m, errcheck=True)
    return np.column_stack([x, y, z])


def ecef2geodetic(
    xyz: FloatArray, *, ellps: str = "GRS80"
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(lon [deg], lat [deg], h [m]) of ECEF points (n, 3) in m."""
    x, y, z = np.asarray(xyz, dtype=float).T
    lon, lat, h = _cart(ellps).transform(x, y, z, direction="INVERSE", errcheck=True)
    return np.asarray(lon), np.asarray(lat), np.asarray(h)


def ecef2enu_matrix(lon_deg: FloatArray, lat_deg: FloatArray) -> FloatArray:
    """Rotations (n, 3, 3) taking ECEF vectors to local East, North, Up.

    Examples
    --------
    >>> ecef2enu_matrix(np.array([0.0]), np.array([0.0]))[0]  # on the equator at Greenwich
    array([[-0.,  1.,  0.],
           [-0., -0.,  1.],
           [ 1.,  0.,  0.]])
    """
    lon, lat = np.radians(lon_deg), np.radians(lat_deg)
    sl, cl, sp, cp = np.sin(lon), np.cos(lon), np.sin(lat), np.cos(lat)
    z = np.zeros_like(sl)
    return np.stack(
        [
            np.stack([-sl, cl, z], axis=-1),
            np.stack([-sp * cl, -sp * sl, cp], axis=-1),
            np.stack([cp * cl, cp * sl, sp], axis=-1),
        ],
        axis=-2,
    )


#: Stations farther than this from the GRS80 ellipsoid mean the input is not geocentric.
GEOCENTRIC_HEIGHT_LIMIT_M = 50e3

LocalAxes = Literal["enu", "xyz"]


@dataclass(frozen=True)
class AxesLabels:
    """How reports and the service name the components of a displacement.

    The ``*_enu_m`` arrays of an analysis are stored in the order (E, N, U) for
    ``"enu"`` and (x, y, z) for ``"xyz"``; reports show them in ``report_order``
    (North first, the surveyor's habit, for ``"enu"``).

    Attributes
    ----------
    kind : {"enu", "xyz"}
    components : (3,) tuple of str
        Short names in storage order: ``("E", "N", "U")`` or ``("x", "y", "z")``.
    names : (3,) tuple of str
        Long names in storage order (``"East"``, ...).
    report_order : (3,) tuple of int
        Indices into the storage order, in the order reports show them.
    system : str
        The axes in words, for a sentence (``"local system"``); :meth:`described` adds
        the components in the order a table shows them.
    horizontal : str
        What "horizontal" is: ``"horizontal"`` or ``"x-y"``.
    azimuth : str
        What an ellipse's angle is measured from.
    frame : str
        What the coordinates are: ``"ECEF"`` or ``"Cartesian"``.
    """

    kind: LocalAxes
    components: tuple[str, str, str]
    names: tuple[str, str, str]
    report_order: tuple[int, int, int]
    system: str
    horizontal: str
    azimuth: str
    frame: str

    @property
    def report_components(self) -> tuple[str, ...]:
        """``components`` in ``report_order``."""
        return tuple(self.components[k] for k in self.report_order)

    def described(self, order: tuple[int, int, int] = (0, 1, 2)) -> str:
        """:attr:`system` with the long names in ``order`` (the columns of the table it
        heads: ``report_order`` for the analysis reports, storage order by default),
        e.g. ``"local system (East, North, Up)"``."""
        return f"{self.system} ({', '.join(self.names[k] for k in order)})"


AXES_LABELS: dict[str, AxesLabels] = {
    "enu": AxesLabels(
        "enu",
        ("E", "N", "U"),
        ("East", "North", "Up"),
        (1, 0, 2),
        "local system",
        "horizontal",
        "azimuth",
        "ECEF",
    ),
    "xyz": AxesLabels(
        "xyz",
        ("x", "y", "z"),
        ("x", "y", "z"),
        (0, 1, 2),
        "the input axes",
        "x-y",
        "angle from y to x",
        "Cartesian",
    ),
}
"""The labels of each kind of reporting axes (:func:`local_axes` decides the kind)."""


def local_axes(xyz: FloatArray) -> tuple[FloatArray, LocalAxes]:
    """The axes displacements are reported in, as rotations (n, 3, 3) from the input axes.

    Geocentric input (every station within ``GEOCENTRIC_HEIGHT_LIMIT_M`` of the
    ellipsoid): local East, North, Up at each station, ``"enu"``. Any other Cartesian
    frame (a photogrammetric or engineering frame in metres about its own origin):
    the identity, ``"xyz"`` -- its own x, y, z axes, with "horizontal" meaning x, y.
    """
    rotations, kinds = local_axes_of_epochs(np.asarray(xyz, dtype=float)[None])
    return rotations[0], kinds[0]


def local_axes_of_epochs(xyz: FloatArray) -> tuple[FloatArray, tuple[LocalAxes, ...]]:
    """:func:`local_axes` of each epoch of ``xyz`` (B, n, 3), m: the rotations
    (B, n, 3, 3) and the kind of each epoch (B,), decided epoch by epoch."""
    B, n = xyz.shape[:2]
    lon, lat, h = ecef2geodetic(xyz.reshape(-1, 3))
    geocentric = np.asarray((np.abs(h) <= GEOCENTRIC_HEIGHT_LIMIT_M).reshape(B, n).all(axis=1))
    rotations = np.broadcast_to(np.eye(3), (B, n, 3, 3)).copy()
    if geocentric.any():
        enu = ecef2enu_matrix(lon, lat).reshape(B, n, 3, 3)
        rotations[geocentric] = enu[geocentric]
    kinds: tuple[LocalAxes, ...] = tuple("enu" if g else "xyz" for g in geocentric.tolist())
    return rotations, kinds


def plan_coordinates(xyz: FloatArray) -> tuple[FloatArray, FloatArray | None]:
    """Plan coordinates of stations for a map: (n, 2) metres about their centroid, and
    (n, 2) longitude, latitude in degrees (GRS80) for geocentric input, else None.

    Geocentric input (:func:`local_axes`): East, North in the local frame of the
    centroid's point on the ellipsoid; any other frame: its own x, y about the centroid.
    """
    xyz = np.asarray(xyz, dtype=float)
    _, axes = local_axes(xyz)
    centred = xyz - xyz.mean(axis=0)
    if axes == "xyz":
        return centred[:, :2], None
    lon, lat, _ = ecef2geodetic(xyz)
    c_lon, c_lat, _ = ecef2geodetic(xyz.mean(axis=0)[None])
    R = ecef2enu_matrix(c_lon, c_lat)[0]
    return (centred @ R.T)[:, :2], np.column_stack([lon, lat])


@cache
def _frame_transformer(source: str, target: str) -> Transformer:
    tr = Transformer.from_crs(
        f"EPSG:{GEOCENTRIC_EPSG[source]}", f"EPSG:{GEOCENTRIC_EPSG[target]}", always_xy=True
    )
    if "ballpark" in tr.description.lower() or "null" in tr.description.lower():
        raise FrameError(
            f"PROJ has no transformation from {source} to {target} (it offers {tr.description!r})."
        )
    return tr


def transform_frame(
    xyz: FloatArray,
    cov: FloatArray,
    full_cov: FloatArray | None,
    epochs: FloatArray,
    source: str,
    target: str,
) -> tuple[FloatArray, FloatArray, FloatArray | None, str]:
    """Move coordinates from frame ``source`` to ``target`` at each station's epoch.

    The time-dependent Helmert transformation of PROJ is evaluated at the epoch
    of each point (passed explicitly: without it PROJ would use the
    transformation's reference epoch). It is affine in the position, so its
    Jacobian from central differences of 1 m is exact to rounding; the
    covariance is propagated as ``J C J^T``.

    Parameters
    ----------
    xyz : (n, 3) ndarray, m
    cov : (n, 3, 3) ndarray, m^2
    full_cov : (3n, 3n) ndarray or None, m^2
    epochs : (n,) ndarray, decimal years
    source, target : str
        Frame names (any spelling :func:`normalize_frame` accepts).

    Returns
    -------
    xyz, cov, full_cov, description
        Transformed values and PROJ's name of the operation used.
    """
    src, dst = normalize_frame(source), normalize_frame(target)
    if src == dst:
        return xyz, cov, full_cov, "identity"
    if not np.all(np.isfinite(epochs)):
        raise FrameError(
            f"moving from {src} to {dst} needs the epoch of every station; some are unknown."
        )
    tr = _frame_transformer(src, dst)

    def apply(points: FloatArray) -> FloatArray:
        x, y, z, _ = tr.transform(points[:, 0], points[:, 1], points[:, 2], epochs, errcheck=True)
        return np.column_stack([x, y, z])

    out = apply(xyz)
    step_m = 1.0
    J = np.stack(
        [(apply(xyz + step_m * e) - apply(xyz - step_m * e)) / (2 * step_m) for e in np.eye(3)],
        axis=-1,
    )  # (n, 3, 3): J[a, i, k] = d out_i / d in_k
    new_cov = J @ cov @ np.swapaxes(J, 1, 2)
    new_full = None
    if full_cov is not None:
        n = xyz.shape[0]
        c4 = full_cov.reshape(n, 3, n, 3)
        new_full = np.einsum("aij,ajbk,blk->aibl", J, c4, J).reshape(3 * n, 3 * n)
    return out, new_cov, new_full, tr.description
