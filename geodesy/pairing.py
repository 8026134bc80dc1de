"""Two epochs matched by station id in one frame, and the estimates of the pair."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from geodesy._typing import FloatArray
from geodesy._words import counted
from geodesy.covariance import has_correlations
from geodesy.deformation import DeformationResult, analyze_deformation, analyze_deformation_batch
from geodesy.deformation.batch import batch_analysis_runs
from geodesy.exceptions import DegenerateGeometryError, GeodesyError
from geodesy.frames import normalize_frame
from geodesy.options import AnalysisOptions, EstimationOptions
from geodesy.similarity import (
    SimilarityBatch,
    SimilarityResult,
    estimate_similarity,
    estimate_similarity_batch,
)
from geodesy.similarity.batch import batch_runs
from geodesy.similarity.batch_result import concatenate
from geodesy.stations import StationSet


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

    @property
    def covariances(self) -> tuple[FloatArray, FloatArray]:
        """What the estimators get of each epoch: its full (3n, 3n) covariance where its
        file gave one with correlations between stations (SINEX), else its (n, 3, 3)
        blocks (a matrix with nothing off the station blocks is the blocks, and costs
        O(n) rather than O(n^3)). ``covariance="blocks"`` drops the correlations."""
        return _covariance_of(self.source), _covariance_of(self.target)

    def estimate(self, options: EstimationOptions | None = None) -> SimilarityResult:
        """:func:`geodesy.estimate_similarity` of the pair (default options if none)."""
        s, t = self.source, self.target
        return estimate_similarity(s.xyz, t.xyz, *self.covariances, ids=s.ids, options=options)

    def analyze(self, options: AnalysisOptions | None = None) -> DeformationResult:
        """:func:`geodesy.analyze_deformation` of the pair (default options if none)."""
        s, t = self.source, self.target
        return analyze_deformation(s.xyz, t.xyz, *self.covariances, ids=s.ids, options=options)


def pair_epochs(source: StationSet, target: StationSet, *, frame: str | None = None) -> EpochPair:
    """Match two epochs by station id (order of ``source``), in one reference frame.

    Parameters
    ----------
    source, target : StationSet
        Epoch 1 ("from") and epoch 2 ("to").
    frame : str, optional
        Frame of a set whose files name none.

    Raises
    ------
    DegenerateGeometryError
        Fewer than 3 common stations; the message lists the unmatched ids.

    See Also
    --------
    geodesy.read_stations
        Station files of any supported format.
    geodesy.analyze_deformation
        What the pair's ``analyze`` runs.

    Notes
    -----
    When the two sets are in different frames, ``target`` is moved into the
    frame of ``source`` at its own epochs (:meth:`StationSet.to_frame`).

    Examples
    --------
    >>> import numpy as np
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
            f"only {counted(len(common), 'station')} in common between "
            f"{source.source or 'the source'} and "
            f"{target.source or 'the target'} (need 3); only in source: {list(only_src)}, "
            f"only in target: {list(only_tgt)}."
        )
    return EpochPair(source.subset(common), target.subset(common), only_src, only_tgt, tuple(notes))


def _covariance_of(stations: StationSet) -> FloatArray:
    full = stations.full_cov
    return full if full is not None and has_correlations(full) else stations.cov


def estimate_pairs(
    pairs: Sequence[EpochPair], options: EstimationOptions | None = None
) -> SimilarityBatch:
    """The similarity of every pair, in order: one :func:`estimate_similarity_batch` over
    the pairs whose covariances are blocks (stacked over the union of their stations,
    the absent ones masked), :meth:`EpochPair.estimate` for the others (correlated
    full covariances) and for options the batch does not run. A pair that fails has its
    error in ``errors``; the others are unaffected.
    """
    opts = options or EstimationOptions()
    correlated = [
        opts.covariance == "full" and any(c.ndim == 2 for c in p.covariances) for p in pairs
    ]
    runs = batch_runs(opts)
    stacked = [b for b, c in enumerate(correlated) if runs and not c]
    singles = [b for b, c in enumerate(correlated) if not (runs and not c)]
    rows: list[SimilarityResult | str] = []
    for b in singles:
        try:
            rows.append(pairs[b].estimate(opts))
        except GeodesyError as err:
            rows.append(str(err))
    parts = [SimilarityBatch.of(rows, opts.uncertainty)]
    if stacked:
        parts.append(_stacked_estimate([pairs[b] for b in stacked], opts))
    # the parts hold the pairs singles + stacked: put them back in the pairs' order
    return concatenate(parts).take(np.argsort(singles + stacked, kind="stable"))


def _stacked_estimate(pairs: Sequence[EpochPair], opts: EstimationOptions) -> SimilarityBatch:
    """:func:`estimate_similarity_batch` of pairs with block covariances (masked union)."""
    ids = list(dict.fromkeys(i for p in pairs for i in p.source.ids))
    column = {sid: k for k, sid in enumerate(ids)}
    B, n = len(pairs), len(ids)
    src, tgt = np.zeros((B, n, 3)), np.zeros((B, n, 3))
    cs, ct = np.tile(np.eye(3), (B, n, 1, 1)), np.tile(np.eye(3), (B, n, 1, 1))
    mask = np.zeros((B, n), dtype=bool)
    for b, p in enumerate(pairs):
        cols = [column[sid] for sid in p.source.ids]
        src[b, cols], tgt[b, cols] = p.source.xyz, p.target.xyz
        cs[b, cols], ct[b, cols] = p.source.cov, p.target.cov
        mask[b, cols] = True
    return estimate_similarity_batch(src, tgt, cs, ct, mask=mask, options=opts)


def analyze_pairs(
    pairs: Sequence[EpochPair], options: AnalysisOptions | None = None
) -> list[DeformationResult | GeodesyError]:
    """:meth:`EpochPair.analyze` of every pair, in order: one
    :func:`~geodesy.deformation.analyze_deformation_batch` over each group of pairs of the
    same stations with block covariances, when the options run as a batch
    (:func:`~geodesy.deformation.batch.batch_analysis_runs`); each other pair alone. A
    pair that fails has the library's error in place of its result; the others are
    unaffected.
    """
    opts = options or AnalysisOptions()
    out: list[DeformationResult | GeodesyError | None] = [None] * len(pairs)
    groups: dict[tuple[str, ...], list[int]] = {}
    runs = batch_analysis_runs(opts)
    for b, p in enumerate(pairs):
        if runs and all(c.ndim == 3 for c in p.covariances):
            groups.setdefault(p.source.ids, []).append(b)
    for ids, members in groups.items():
        if len(members) < 2:
            continue
        batch = analyze_deformation_batch(
            *stack_pairs([pairs[b] for b in members]), ids=ids, options=opts
        )
        for k, b in enumerate(members):
            out[b] = _outcome(partial(batch.result, k))
    for b, p in enumerate(pairs):
        if out[b] is None:
            out[b] = _outcome(partial(p.analyze, opts))
    return [r for r in out if r is not None]


def stack_pairs(
    pairs: Sequence[EpochPair],
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The stacks ``(B, n, 3)`` (m) and ``(B, n, 3, 3)`` (m^2, per-station blocks) of the
    source and target of pairs of the same stations, in the order of
    :func:`~geodesy.deformation.analyze_deformation_batch`'s arguments."""
    return (
        np.stack([p.source.xyz for p in pairs]),
        np.stack([p.target.xyz for p in pairs]),
        np.stack([p.source.cov for p in pairs]),
        np.stack([p.target.cov for p in pairs]),
    )


def _outcome(analyze: Callable[[], DeformationResult]) -> DeformationResult | GeodesyError:
    try:
        return analyze()
    except GeodesyError as err:
        return err
