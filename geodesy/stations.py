"""Station sets (one epoch of coordinates with covariances) and pairing of two epochs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geodesy._typing import FloatArray
from geodesy.exceptions import DegenerateGeometryError


@dataclass(frozen=True)
class StationSet:
    """Coordinates of one epoch.

    Attributes
    ----------
    ids : tuple of str
        Station ids, unique.
    positions : (n, 3) ndarray
        ECEF coordinates (m).
    covariances : (n, 3, 3) ndarray
        Per-station covariance (m^2).
    epochs : (n,) ndarray
        Observation epoch of each station as a decimal year (NaN where not given).
    source : str
        Where the set came from (a file name), for messages.
    """

    ids: tuple[str, ...]
    positions: FloatArray
    covariances: FloatArray
    epochs: FloatArray
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("positions", "covariances", "epochs"):
            value = np.array(getattr(self, name), dtype=float)  # own copy, then freeze it
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return len(self.ids)

    def subset(self, ids: tuple[str, ...]) -> StationSet:
        """The stations ``ids`` in that order (each must be present)."""
        index = {s: i for i, s in enumerate(self.ids)}
        take = np.array([index[s] for s in ids], dtype=int)
        return StationSet(
            ids,
            self.positions[take],
            self.covariances[take],
            self.epochs[take],
            self.source,
        )


@dataclass(frozen=True)
class EpochPair:
    """Two epochs restricted to their common stations, in the same order.

    Attributes
    ----------
    source, target : StationSet
        Epoch 1 ("from") and epoch 2 ("to") on the common stations.
    only_in_source, only_in_target : tuple of str
        Ids present in one epoch only (left out of the pair).
    """

    source: StationSet
    target: StationSet
    only_in_source: tuple[str, ...]
    only_in_target: tuple[str, ...]


def pair_epochs(source: StationSet, target: StationSet) -> EpochPair:
    """Match two epochs by station id (order of ``source``).

    Raises
    ------
    DegenerateGeometryError
        Fewer than 3 common stations; the message lists the unmatched ids.

    Examples
    --------
    >>> xyz, cov, epochs = np.ones((4, 3)), np.zeros((4, 3, 3)), np.full(4, np.nan)
    >>> a = StationSet(("A", "B", "C", "D"), xyz, cov, epochs)
    >>> b = StationSet(("D", "C", "B", "E"), xyz, cov, epochs)
    >>> p = pair_epochs(a, b)
    >>> p.source.ids, p.only_in_source, p.only_in_target
    (('B', 'C', 'D'), ('A',), ('E',))
    """
    in_target = set(target.ids)
    common = tuple(s for s in source.ids if s in in_target)
    only_src = tuple(s for s in source.ids if s not in in_target)
    in_source = set(source.ids)
    only_tgt = tuple(s for s in target.ids if s not in in_source)
    if len(common) < 3:
        raise DegenerateGeometryError(
            f"only {len(common)} stations are common to {source.source or 'the source'} and "
            f"{target.source or 'the target'} (need 3); only in source: {list(only_src)}, "
            f"only in target: {list(only_tgt)}."
        )
    return EpochPair(source.subset(common), target.subset(common), only_src, only_tgt)
