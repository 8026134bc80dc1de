"""Station time series aligned into the epochs of a network.

A monitoring network takes epochs: every station's position at one time. Station
series (:func:`geodesy.timeseries.read_series`, one station a file) give each
station's records at its own times; :func:`align_series` cuts them into network
epochs by a rule:

* ``"day"`` (default): one epoch per UTC calendar day, at 12:00 (daily solutions);
* ``"epoch"``: records at the same time (to 1e-5 yr, 5 minutes) form an epoch.

A station without a record in an epoch is absent from it (the network shows it as
``no_data`` there). Positions are ECEF: each record's ENU displacement added to the
series' reference position, or, for formats of displacements only (NGL ``.tenv``, JPL
``.series``), to the station's position in ``positions``; covariances are rotated
with it.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from geodesy._typing import FloatArray
from geodesy.epochs import decimal_year, to_datetime
from geodesy.exceptions import OptionError
from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.stations import StationSet
from geodesy.timeseries.series import TimeSeries

AlignRule = Literal["day", "epoch"]
ALIGN_RULES: tuple[AlignRule, ...] = get_args(AlignRule)
_EPOCH_KEY_PER_YEAR = 100_000


@dataclass(frozen=True)
class Alignment:
    """The network epochs of some series, and the series that could not go in.

    Attributes
    ----------
    epochs : list of StationSet
        In time order; each station's epoch is the epoch's (noon of the day, rule
        ``"day"``).
    failed : dict of str to str
        Series (by ``source``) left out, and why.
    stations : dict of str to int
        Records of each station that went in.
    """

    epochs: list[StationSet]
    failed: dict[str, str]
    stations: dict[str, int]


def align_series(
    series: Sequence[TimeSeries],
    *,
    positions: StationSet | None = None,
    rule: AlignRule = "day",
) -> Alignment:
    """Cut station series into network epochs by ``rule`` (see the module).

    Parameters
    ----------
    series : sequence of TimeSeries
        One station each (ids unique: a second series of a station is left out).
    positions : StationSet, optional
        ECEF positions (m) of the stations whose series give displacements only.
    rule : {"day", "epoch"}

    Returns
    -------
    Alignment
        A series is left out (``failed``) when it has no position, two records in one
        epoch, or a station another series already gave.
    """
    if rule not in ALIGN_RULES:
        raise OptionError(f"align_series: rule must be one of {ALIGN_RULES}, got {rule!r}.")
    known = {} if positions is None else dict(zip(positions.ids, positions.xyz, strict=True))
    failed: dict[str, str] = {}
    taken: dict[str, str] = {}
    parts: list[tuple[str, np.ndarray, FloatArray, FloatArray]] = []
    for s in series:
        name = s.source or s.station
        origin = s.reference_xyz_m if s.reference_xyz_m is not None else known.get(s.station)
        if origin is None:
            failed[name] = (
                f"{name}: {s.station}: the file gives displacements only, no position; give "
                "the station positions (a station file of any format: --positions FILE, or "
                "the form field 'positions'), or a network reference epoch that has it"
            )
            continue
        if s.station in taken:
            failed[name] = f"{name}: station {s.station} is in {taken[s.station]} already"
            continue
        keys = _keys(s.epochs, rule)
        if np.any(np.diff(keys) == 0):
            k = int(np.flatnonzero(np.diff(keys) == 0)[0]) + 1
            failed[name] = (
                f"{name}: line {s.lines[k]}: a second record of {s.station} in the epoch of "
                f"{_minute(float(s.epochs[k]))} (rule {rule!r})"
            )
            continue
        taken[s.station] = name
        lon, lat, _ = ecef2geodetic(np.asarray(origin)[None])
        R = ecef2enu_matrix(lon, lat)[0]  # ECEF -> ENU
        xyz = origin + s.enu_m @ R
        cov = np.einsum("ji,njk,kl->nil", R, s.cov_enu_m2, R)
        parts.append((s.station, keys, xyz, cov))
    if not parts:
        return Alignment([], failed, {})
    ids = np.concatenate([np.full(len(k), sid, dtype=object) for sid, k, _, _ in parts])
    keys = np.concatenate([k for _, k, _, _ in parts])
    xyz = np.concatenate([x for _, _, x, _ in parts])
    cov = np.concatenate([c for _, _, _, c in parts])
    order = np.lexsort((ids.astype(str), keys))
    ids, keys, xyz, cov = ids[order], keys[order], xyz[order], cov[order]
    unique, first = np.unique(keys, return_index=True)
    bounds = [*first[1:], len(keys)]
    frames = {s.frame for s in series if s.source not in failed}
    frame = frames.pop() if len(frames) == 1 else None
    epochs = []
    for key, a, b in zip(unique, first, bounds, strict=True):
        t = _epoch_of(int(key), rule)
        epochs.append(
            StationSet(
                tuple(str(i) for i in ids[a:b]),
                xyz[a:b],
                cov[a:b],
                np.full(b - a, t),
                frame=frame,
                source=f"series, epoch {_minute(t)}",
            )
        )
    return Alignment(epochs, failed, {sid: len(k) for sid, k, _, _ in parts})


def _minute(t: float) -> str:
    """The epoch as a UTC date and time to the nearest minute."""
    when = to_datetime(t) + dt.timedelta(seconds=30)
    return f"{when:%Y-%m-%d %H:%M}"


def _keys(epochs: FloatArray, rule: AlignRule) -> np.ndarray:
    """The epoch key of each record: its UTC day number (``"day"``) or its time in
    units of 1e-5 yr (``"epoch"``)."""
    if rule == "epoch":
        return np.round(np.asarray(epochs) * _EPOCH_KEY_PER_YEAR).astype(np.int64)
    year = np.floor(epochs).astype(np.int64)
    jan1 = (year - 1970).astype("datetime64[Y]").astype("datetime64[D]").astype(np.int64)
    length = (year - 1969).astype("datetime64[Y]").astype("datetime64[D]").astype(np.int64) - jan1
    # days since 1970-01-01 of the record's instant; 1e-9 d keeps a midnight in its day
    return jan1 + np.floor((epochs - year) * length + 1e-9).astype(np.int64)


def _epoch_of(key: int, rule: AlignRule) -> float:
    if rule == "epoch":
        return key / _EPOCH_KEY_PER_YEAR
    day = dt.datetime(1970, 1, 1, 12) + dt.timedelta(days=key)
    return decimal_year(day)
