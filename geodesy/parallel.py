"""Chunks of independent work, in this process or as the tasks of a Dask cluster.

:func:`map_chunks` is what ``geodesy batch``, a monitoring network's backfill and
``geodesy series velocity`` share: the same chunks run either way, so the results are
identical. Dask is an optional dependency (``pip install geodesy[dask]``); without a
scheduler nothing of it is imported.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from geodesy.exceptions import MissingDependencyError

Row = TypeVar("Row")


def map_chunks(
    work: Callable[..., list[Row]],
    chunks: Sequence[Sequence[Any]],
    shared: tuple[Any, ...] = (),
    *,
    scheduler: str | None = None,
    progress: Callable[[int], object] | None = None,
) -> list[Row]:
    """``work(chunk, *shared)`` for each chunk; the rows in the order of the chunks.

    Parameters
    ----------
    work : callable
        A module-level function (Dask pickles it by reference) returning a list of rows.
    chunks : sequence of sequences
    shared : tuple
        Arguments every chunk needs (a reference epoch, options): sent once to every
        worker, not with each task.
    scheduler : str, optional
        Address of a running ``dask.distributed`` scheduler (``tcp://host:8786``): the
        chunks run as its tasks, named after ``work``. None: here, one after the other.
    progress : callable, optional
        Called with the length of each chunk done.

    Raises
    ------
    ImportError
        ``scheduler`` given and Dask not installed (``pip install geodesy[dask]``).
    """
    if scheduler is None:
        rows: list[Row] = []
        for chunk in chunks:
            rows += work(chunk, *shared)
            if progress is not None:
                progress(len(chunk))
        return rows
    try:
        from distributed import Client, as_completed
    except ImportError as err:  # pragma: no cover - the extra is installed by make test
        raise MissingDependencyError(
            "a Dask scheduler needs the dask extra: pip install 'geodesy[dask]'"
        ) from err
    with Client(scheduler) as client:
        [together] = client.scatter([shared], broadcast=True)  # one object, all workers
        futures = [
            client.submit(_call, work, chunk, together, key=f"{work.__name__}-{uuid.uuid4().hex}")
            for chunk in chunks
        ]
        sizes = {f.key: len(c) for f, c in zip(futures, chunks, strict=True)}
        done = {}
        for future in as_completed(futures):
            done[future.key] = future.result()
            if progress is not None:
                progress(sizes[future.key])
        return [row for f in futures for row in done[f.key]]


def _call(
    work: Callable[..., list[Row]], chunk: Sequence[Any], shared: tuple[Any, ...]
) -> list[Row]:
    return work(chunk, *shared)
