"""Reprocessing many epochs against one reference: in this process or on a Dask cluster.

The epochs are cut into fixed chunks of :data:`CHUNK_EPOCHS`; each chunk is read,
paired with the reference and estimated at once (:func:`geodesy.pairing.estimate_pairs`,
one vectorised estimate). The chunks are the same whether they run here, one after
the other, or as the tasks of a ``dask.distributed`` cluster (``scheduler=``), so the
results are identical, digit for digit. An epoch that cannot be read or estimated is
an error row; the others go on.

:func:`analyze_epochs` runs the deformation analysis of each epoch the same way (a
monitoring network's backfill): a chunk's epochs of the same stations as one
:func:`~geodesy.deformation.analyze_deformation_batch` (:func:`geodesy.pairing.analyze_pairs`).

The chunks run through :func:`geodesy.parallel.map_chunks`.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, TextIO

from geodesy._typing import FloatArray
from geodesy.deformation import DeformationResult
from geodesy.exceptions import GeodesyError, InputShapeError
from geodesy.options import AnalysisOptions, EstimationOptions
from geodesy.pairing import EpochPair, analyze_pairs, estimate_pairs, pair_epochs
from geodesy.parallel import map_chunks
from geodesy.similarity import PARAMETER_NAMES
from geodesy.stations import StationSet

if TYPE_CHECKING:  # the monitoring package builds on this module
    from geodesy.monitoring.reference import ExpectedPositions

CHUNK_EPOCHS = 50
"""Epochs per chunk (per Dask task): enough for the vectorised estimate to pay, few
enough to spread a few hundred epochs over the workers."""

Reader = Callable[[str], StationSet]
"""``read(key) -> StationSet``: how an epoch is read (a picklable callable for Dask)."""
Selector = Callable[[EpochPair], EpochPair]


@dataclass(frozen=True)
class EpochEstimate:
    """One epoch against the reference.

    Attributes
    ----------
    key : str
        What the epoch was read from (a file, a dataset).
    epoch : float or None
        Decimal year of the epoch, if its data give one.
    n_stations : int
        Stations common to the epoch and the reference (0 for an error).
    parameters, sigmas : (7,) ndarray or None
        The similarity (units of :data:`geodesy.similarity.PARAMETER_NAMES`) and its
        standard deviations as the ``uncertainty`` option says.
    variance_factor : float or None
        ``2J / dof``.
    error : str or None
        Why there is no estimate.
    """

    key: str
    epoch: float | None
    n_stations: int
    parameters: FloatArray | None
    sigmas: FloatArray | None
    variance_factor: float | None
    error: str | None = None


def write_estimates_csv(
    out: TextIO, estimates: Iterable[EpochEstimate], *, key_column: str = "file"
) -> int:
    """Write ``estimates`` as the batch CSV (the command line's ``geodesy batch`` and the
    service's ``GET /v1/batches/{id}.csv``): a row per epoch, with the columns
    ``key_column``, ``epoch_year``, ``n_stations``, the seven parameters and their sigmas in
    the units of :data:`~geodesy.similarity.PARAMETER_NAMES` (m, mas, ppb), the variance
    factor and the error; an epoch without an estimate has blank figures and its reason.

    Returns
    -------
    int
        The number of rows written.
    """
    names = list(PARAMETER_NAMES)
    w = csv.writer(out)
    w.writerow(
        [
            key_column,
            "epoch_year",
            "n_stations",
            *names,
            *[f"sigma_{n}" for n in names],
            "variance_factor",
            "error",
        ]
    )
    blank = [""] * len(names)
    count = 0
    for e in estimates:
        w.writerow(
            [
                e.key,
                "" if e.epoch is None else e.epoch,
                e.n_stations,
                *(blank if e.parameters is None else e.parameters),
                *(blank if e.sigmas is None else e.sigmas),
                "" if e.variance_factor is None else e.variance_factor,
                e.error or "",
            ]
        )
        count += 1
    return count


def estimate_chunk(
    keys: Sequence[str],
    reference: StationSet,
    read: Reader,
    options: EstimationOptions,
    select: Selector | None = None,
) -> list[EpochEstimate]:
    """Read, pair and estimate the epochs ``keys`` (one task of :func:`reprocess`)."""
    read_sets, failed = _read_all(keys, read)
    pairs = _pair_all(dict.fromkeys(read_sets, reference), read_sets, select, failed)
    batch = estimate_pairs(list(pairs.values()), options)
    index = {key: i for i, key in enumerate(pairs)}
    sigmas = batch.reported_sigmas
    out = []
    for key in keys:
        i = index.get(key)
        error = str(failed[key]) if i is None else batch.errors[i]
        if i is None or error is not None:
            out.append(EpochEstimate(key, None, 0, None, None, None, error))
            continue
        pair = pairs[key]
        out.append(
            EpochEstimate(
                key,
                pair.target.epoch,
                len(pair.source),
                batch.parameters[i],
                sigmas[i],
                float(batch.variance_factor[i]),
            )
        )
    return out


def reprocess(
    reference: StationSet,
    keys: Sequence[str],
    read: Reader,
    options: EstimationOptions | None = None,
    *,
    select: Selector | None = None,
    scheduler: str | None = None,
    progress: Callable[[int], object] | None = None,
) -> list[EpochEstimate]:
    """Every epoch of ``keys`` against ``reference``, in the order of ``keys``.

    Parameters
    ----------
    reference : StationSet
        The reference epoch ("from").
    keys : sequence of str
        The epochs, as ``read`` knows them (file paths for the command line).
    read : callable
        ``read(key) -> StationSet``; picklable when ``scheduler`` is given (a
        module-level function or a :func:`functools.partial` of one).
    options : EstimationOptions, optional
    select : callable, optional
        ``select(pair) -> pair``, e.g. the stations to include or exclude.
    scheduler : str, optional
        Address of a running ``dask.distributed`` scheduler (``tcp://host:8786``): the
        chunks run as its tasks. None: in this process.
    progress : callable, optional
        Called with the number of epochs of each chunk done.

    Raises
    ------
    ImportError
        ``scheduler`` given and Dask not installed (``pip install geodesy[dask]``).
    """
    opts = options or EstimationOptions()
    shared = (reference, read, opts, select)
    return map_chunks(estimate_chunk, _chunks(keys), shared, scheduler=scheduler, progress=progress)


@dataclass(frozen=True)
class EpochAnalysis:
    """The deformation analysis of one epoch against the reference, or why there is none."""

    key: str
    result: DeformationResult | None
    error: str | None = None
    error_type: str | None = None
    """The class name of the error (the exception itself may not pickle)."""
    n_stations: int = 0
    """Stations in the epoch as read (not only those common with the reference)."""
    epoch: float | None = None
    """The epoch the data give (decimal year), if any."""


def analyze_chunk(
    keys: Sequence[str],
    reference: StationSet | ExpectedPositions,
    read: Reader,
    options: AnalysisOptions,
    select: Selector | None = None,
) -> list[EpochAnalysis]:
    """Read, pair and analyse the epochs ``keys`` (one task of :func:`analyze_epochs`)."""
    read_sets, failed = _read_all(keys, read)
    pairs = _pair_all(_expected(reference, read_sets, failed), read_sets, select, failed)
    out = {k: EpochAnalysis(k, None, str(err), type(err).__name__) for k, err in failed.items()}
    # the chunk's epochs of the same stations as one batch
    for key, result in zip(pairs, analyze_pairs(list(pairs.values()), options), strict=True):
        if isinstance(result, GeodesyError):
            out[key] = EpochAnalysis(key, None, str(result), type(result).__name__)
        else:
            sset = read_sets[key]
            out[key] = EpochAnalysis(key, result, n_stations=len(sset), epoch=sset.epoch)
    return [out[key] for key in keys]


Failures = dict[str, Exception]
"""Why an epoch of a chunk has no pair, by key: the error of reading or pairing it."""


def _read_all(keys: Sequence[str], read: Reader) -> tuple[dict[str, StationSet], Failures]:
    """The station sets of ``keys`` that could be read, and the errors of the others."""
    read_sets: dict[str, StationSet] = {}
    failed: Failures = {}
    for key in keys:
        try:
            read_sets[key] = read(key)
        except (GeodesyError, OSError) as err:
            failed[key] = err
    return read_sets, failed


def _pair_all(
    references: Mapping[str, StationSet],
    read_sets: Mapping[str, StationSet],
    select: Selector | None,
    failed: Failures,
) -> dict[str, EpochPair]:
    """Each epoch that has a reference paired with it (and ``select``-ed); the errors of
    those that cannot be paired go to ``failed``."""
    pairs: dict[str, EpochPair] = {}
    for key, reference in references.items():
        try:
            pair = pair_epochs(reference, read_sets[key])
            pairs[key] = pair if select is None else select(pair)
        except (GeodesyError, OSError) as err:
            failed[key] = err
    return pairs


def _expected(
    reference: StationSet | ExpectedPositions,
    read_sets: Mapping[str, StationSet],
    failed: Failures,
) -> dict[str, StationSet]:
    """The reference of each epoch read: the one reference epoch, or the model's
    expected positions at the epoch (one prediction for the whole chunk); an epoch
    without a date goes to ``failed`` when a model needs it."""
    if isinstance(reference, StationSet):
        return dict.fromkeys(read_sets, reference)
    dated = {}
    for key, stations in read_sets.items():
        if stations.epoch is None:
            failed[key] = InputShapeError(
                f"{key}: the epoch is unknown; the reference model needs it"
            )
        else:
            dated[key] = stations.epoch
    return dict(zip(dated, reference.at(list(dated.values())), strict=True)) if dated else {}


def analyze_epochs(
    reference: StationSet | ExpectedPositions,
    keys: Sequence[str],
    read: Reader,
    options: AnalysisOptions | None = None,
    *,
    scheduler: str | None = None,
    progress: Callable[[int], object] | None = None,
) -> list[EpochAnalysis]:
    """The deformation analysis (:func:`~geodesy.deformation.analyze_deformation`) of every
    epoch of ``keys`` against ``reference``, in the order of ``keys``: a monitoring
    network's backfill. ``reference`` is one reference epoch, or a reference model
    (:class:`geodesy.monitoring.ReferenceModel`,
    :class:`~geodesy.monitoring.SolutionReference`) whose expected positions at each
    epoch are its reference. Chunks, ``read``, ``scheduler`` and ``progress`` as
    :func:`reprocess`; each analysis is independent of the others, so the results are
    those of analysing the epochs one by one."""
    opts = options or AnalysisOptions()
    shared = (reference, read, opts, None)
    return map_chunks(analyze_chunk, _chunks(keys), shared, scheduler=scheduler, progress=progress)


def _chunks(keys: Sequence[str]) -> list[list[str]]:
    return [list(keys[k : k + CHUNK_EPOCHS]) for k in range(0, len(keys), CHUNK_EPOCHS)]
