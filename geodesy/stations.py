"""Station sets (one epoch of coordinates with covariances) and pairing of two epochs."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from geodesy._typing import FloatArray
from geodesy.deformation import DeformationResult, analyze_deformation
from geodesy.exceptions import DegenerateGeometryError, FrameError
from geodesy.frames import normalize_frame, transform_frame
from geodesy.similarity import SimilarityResult, estimate_similarity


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
        for name in ("xyz", "cov", "epochs", "full_cov"):
            value = getattr(self, name)
            if value is None:
                continue
            value = np.array(value, dtype=float)  # own copy, then freeze it
            value.flags.writeable = False
            object.__setattr__(self, name, value)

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
            raise FrameError(f"{self.source or 'station set'}: its frame is unknown; pass frame=.")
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


def blocks_of(full_cov: FloatArray) -> FloatArray:
    """The (n, 3, 3) diagonal blocks of a (3n, 3n) covariance."""
    n = full_cov.shape[0] // 3
    idx = np.arange(n)
    return full_cov.reshape(n, 3, n, 3)[idx, :, idx, :]


@dataclass(frozen=True)
class EpochPair:
    """Two epochs restricted to their common stations, in the same order.

    Attributes
    ----------
    source, target : StationSet
        Epoch 1 ("from") and epoch 2 ("to") on the common stations.
    only_in_source, only_in_target : tuple of str
        Ids present in one epoch only (left out of the pair).
    notes : tuple of str
        What pairing did (a frame transformation, an assumed frame).
    """

    source: StationSet
    target: StationSet
    only_in_source: tuple[str, ...]
    only_in_target: tuple[str, ...]
    notes: tuple[str, ...] = ()

    def estimate(self, **options: Any) -> SimilarityResult:
        """:func:`geodesy.estimate_similarity` of the pair (options passed through)."""
        s, t = self.source, self.target
        return estimate_similarity(s.xyz, t.xyz, s.cov, t.cov, ids=s.ids, **options)

    def analyze(self, **options: Any) -> DeformationResult:
        """:func:`geodesy.analyze_deformation` of the pair (options passed through)."""
        s, t = self.source, self.target
        return analyze_deformation(s.xyz, t.xyz, s.cov, t.cov, ids=s.ids, **options)


def pair_epochs(source: StationSet, target: StationSet, *, frame: str | None = None) -> EpochPair:
    """Match two epochs by station id (order of ``source``), in one reference frame.

    Parameters
    ----------
    source, target : StationSet
        Epoch 1 ("from") and epoch 2 ("to").
    frame : str, optional
        Frame of a set whose files name none.

    When the two sets are in different frames, ``target`` is moved into the
    frame of ``source`` at its own epochs (:meth:`StationSet.to_frame`).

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
    notes: list[str] = []
    src_frame, tgt_frame = source.frame or frame, target.frame or frame
    if src_frame and tgt_frame:
        source = replace(source, frame=src_frame)
        target = replace(target, frame=tgt_frame)
        if normalize_frame(src_frame) != normalize_frame(tgt_frame):
            target = target.to_frame(src_frame)
            notes.append(target.notes[-1])
    elif src_frame or tgt_frame:
        notes.append(
            f"only one epoch names its frame ({src_frame or tgt_frame}); the other is "
            "assumed to be in the same frame."
        )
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
    return EpochPair(source.subset(common), target.subset(common), only_src, only_tgt, tuple(notes))
