"""Station sets: one epoch of coordinates with their covariances (what every reader returns)."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from geodesy._typing import FloatArray
from geodesy.exceptions import FrameError, InputShapeError
from geodesy.frames import transform_frame
from geodesy.limits import MAX_COORDINATE

MAX_STATION_ID_LENGTH = 64
"""Longest station id (characters): what every store and report holds."""
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def check_station_ids(ids: Sequence[str], source: str = "") -> None:
    """Station ids are 1 to :data:`MAX_STATION_ID_LENGTH` characters without control
    characters (a NUL, a line break or a tab cannot be stored, written or shown).

    Raises
    ------
    InputShapeError
        Naming the first id that is not.

    Examples
    --------
    >>> check_station_ids(["S01", "IST 2"])
    >>> check_station_ids(["S01", "S0\\n2"], "epoch.csv")
    Traceback (most recent call last):
    ...
    geodesy.exceptions.InputShapeError: epoch.csv: station id 'S0\\n2' holds a control character.
    """
    joined = "".join(ids)  # one scan in C for the common case
    if not _CONTROL.search(joined) and all(0 < len(sid) <= MAX_STATION_ID_LENGTH for sid in ids):
        return
    where = f"{source}: " if source else ""
    for sid in ids:
        if not sid:
            raise InputShapeError(f"{where}an empty station id.")
        if len(sid) > MAX_STATION_ID_LENGTH:
            raise InputShapeError(
                f"{where}station id {sid[:20]!r}... is {len(sid)} characters; at most "
                f"{MAX_STATION_ID_LENGTH}."
            )
        if _CONTROL.search(sid):
            raise InputShapeError(f"{where}station id {sid!r} holds a control character.")


@dataclass(frozen=True)
class StationSet:
    """Coordinates of one epoch with their covariance.

    Attributes
    ----------
    ids : tuple of str
        Station ids, unique.
    xyz : (n, 3) ndarray
        ECEF coordinates (m).
    cov : (n, 3, 3) ndarray
        Per-station covariance blocks (m^2).
    full_cov : (3n, 3n) ndarray or None
        Full covariance with cross-station correlations (m^2), order
        ``x1, y1, z1, x2, ...``; ``None`` when the file gives blocks only.
    epochs : (n,) ndarray
        Epoch of each station's coordinates as a decimal year (NaN where unknown).
    frame : str or None
        Reference frame as named in the file or by the caller (``"ITRF2014"``).
    source : str
        Where the set came from (file names), for messages.
    notes : tuple of str
        Decisions the reader took (segment chosen, epoch propagated, mismatches).
    metadata : mapping
        Format-specific information (header, statistics, per-station fields).
    """

    ids: tuple[str, ...]
    xyz: FloatArray
    cov: FloatArray
    epochs: FloatArray
    full_cov: FloatArray | None = None
    frame: str | None = None
    source: str = ""
    notes: tuple[str, ...] = ()
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_station_ids(self.ids, self.source)
        for name in ("xyz", "cov", "epochs", "full_cov"):
            value = getattr(self, name)
            if value is None:
                continue
            value = np.array(value, dtype=float)  # own copy, then freeze it
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        self._check_coordinates()

    def _check_coordinates(self) -> None:
        """Every coordinate finite and within :data:`~geodesy.limits.MAX_COORDINATE`
        (the rule of every entry path: an upload, an inline epoch, a file)."""
        xyz = self.xyz.reshape(len(self.ids), -1) if self.xyz.size else self.xyz
        good = np.isfinite(xyz).all(axis=-1) & (np.abs(xyz) <= MAX_COORDINATE).all(axis=-1)
        if good.all():
            return
        k = int(np.argmin(good))
        where = f"{self.source}: " if self.source else ""
        raise InputShapeError(
            f"{where}station {self.ids[k]!r}: coordinates {xyz[k].tolist()} must be finite and "
            f"at most {MAX_COORDINATE:g} in magnitude."
        )

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def epoch(self) -> float | None:
        """The common epoch of the set (decimal year): the mean of the known epochs."""
        known = self.epochs[np.isfinite(self.epochs)]
        return float(known.mean()) if known.size else None

    def to_frame(self, frame: str) -> StationSet:
        """The set moved into ``frame`` at each station's epoch (covariance propagated).

        Raises
        ------
        FrameError
            The set has no frame, a frame is unknown, or an epoch is missing.
        """
        if self.frame is None:
            raise FrameError(
                f"{self.source or 'station set'}: its frame is unknown; name it with the "
                "frame option.",
                option="frame",
            )
        xyz, cov, full, how = transform_frame(
            self.xyz, self.cov, self.full_cov, self.epochs, self.frame, frame
        )
        if how == "identity":
            return self
        note = f"moved from {self.frame} to {frame} at the station epochs by PROJ ({how})."
        return replace(
            self, xyz=xyz, cov=cov, full_cov=full, frame=frame, notes=(*self.notes, note)
        )

    def subset(self, ids: tuple[str, ...]) -> StationSet:
        """The stations ``ids`` in that order (each must be present)."""
        index = {s: i for i, s in enumerate(self.ids)}
        take = np.array([index[s] for s in ids], dtype=int)
        full = None
        if self.full_cov is not None:
            rows = (3 * take[:, None] + np.arange(3)).ravel()
            full = self.full_cov[np.ix_(rows, rows)]
        return StationSet(
            ids,
            self.xyz[take],
            self.cov[take],
            self.epochs[take],
            full,
            self.frame,
            self.source,
            self.notes,
            self.metadata,
        )
