"""Stored datasets: atomic upload, summaries, stations as JSON or GeoJSON."""

from __future__ import annotations

import datetime as dt
import io
import os
import re
import shutil
import socket
import tempfile
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from sqlalchemy import delete as sa_delete
from sqlalchemy import select

from app.db import Database, Dataset, Network, NetworkEpoch, now
from app.schemas import DatasetOut
from app.services.errors import (
    InvalidRequestError,
    LibraryError,
    NotFoundError,
    NotGeocentricError,
    ServiceError,
    TooManyStationsError,
)
from geodesy.epochs import EpochLike
from geodesy.exceptions import GeodesyError, StationFileError
from geodesy.frames import ecef2geodetic, local_axes
from geodesy.io import (
    FORMATS,
    TIME_SERIES_FORMATS,
    detect_format,
    read_stations,
    time_series_epochs,
    write_station_csv,
)
from geodesy.stations import StationSet

CHUNK = 1 << 20
MAX_NAME = 200  # the column of a dataset's name (a file's name is its default)
_SAFE = re.compile(r"[^A-Za-z0-9._-]")
_HOST = re.sub(r"[^A-Za-z0-9.]", "_", socket.gethostname())[:32]  # no "-": it separates
_OWNER = f"{_HOST}-{os.getpid()}"


def _printable(text: str) -> bool:
    return text.isprintable()


def uploaded_names(message: str, folder: Path, stored: list[str], original: list[str]) -> str:
    """``message`` with the stored paths replaced by the names the files were uploaded as."""
    message = message.replace(str(folder) + "/", "").replace(str(folder), "")
    for stored_name, name in zip(stored, original, strict=False):
        message = message.replace(stored_name, name or "file")
    return message


def _age_s(path: Path) -> float:
    try:
        return time.time() - path.stat().st_mtime
    except FileNotFoundError:
        return 0.0


def _abandoned(tmp: Path, stale_s: float) -> bool:
    """A staging folder whose owner process is gone (this host), or that is stale."""
    parts = tmp.name.split("-")  # tmp-<host>-<pid>-<id>
    if len(parts) == 4 and parts[1] == _HOST and parts[2].isdigit():
        pid = int(parts[2])
        if pid == os.getpid():
            return False
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            pass  # alive, another user's
    return _age_s(tmp) > stale_s


@dataclass(frozen=True)
class DatasetFiles:
    """A stored dataset's files and format: all :func:`read_dataset` needs (picklable, so
    that a Dask task on another process reads it without the database)."""

    id: str
    name: str
    folder: Path
    files: tuple[str, ...]
    original_names: tuple[str, ...]
    format: str | None


def read_dataset(ds: DatasetFiles, epoch: EpochLike | None = None) -> StationSet:
    """The stations of ``ds`` (at ``epoch`` for a time series); the errors name the
    uploaded files, never stored paths."""
    if is_time_series(ds.format) and epoch is None:
        raise InvalidRequestError(
            f"dataset {ds.id} is a time series: give an epoch",
            field="epoch",
        )
    files, original = list(ds.files), list(ds.original_names)
    try:
        sset = read_stations(
            [ds.folder / f for f in files], format=reading_format(ds.format), epoch=epoch
        )
    except GeodesyError as err:
        raise LibraryError.of(err, uploaded_names(str(err), ds.folder, files, original)) from None
    notes = tuple(uploaded_names(n, ds.folder, files, original) for n in sset.notes)
    return replace(sset, source=f"dataset {ds.name!r}", notes=notes)


def read_stored_epoch(
    epochs: dict[str, tuple[DatasetFiles, str | None]], max_stations: int, key: str
) -> StationSet:
    """The epoch ``key`` of ``epochs`` (dataset files, epoch) as a batch job or a backfill
    reads it (in this process or as a Dask task: picklable with partial): a dataset's
    stations, a bad one as the library's file error (an error row, not a failure)."""
    files, epoch = epochs[key]
    try:
        sset = read_dataset(files, epoch)
    except ServiceError as err:
        raise StationFileError(err.detail) from None
    if len(sset) > max_stations:
        raise StationFileError(
            f"dataset {files.id}: {len(sset)} stations, the limit is {max_stations}"
        )
    return sset


class DatasetStore:
    """Datasets under ``<data_dir>/datasets/<id>/``; rows in the database.

    An upload is written to ``<data_dir>/tmp-<host>-<pid>-<id>/``, parsed, then renamed
    into place and only then recorded: a crash leaves at most a staging folder (or a
    folder without a row). :meth:`cleanup` removes those when no live process owns
    them: a staging folder of a dead process of this host at once, any other only
    when older than ``stale_s`` (it may belong to a process of another host).
    """

    def __init__(
        self, db: Database, data_dir: Path, *, stale_s: float = 3600.0, max_stations: int = 0
    ) -> None:
        self.db = db
        self.root = data_dir.resolve() / "datasets"
        self.tmp_root = data_dir.resolve()
        self.root.mkdir(parents=True, exist_ok=True)
        self.stale_s = stale_s
        self.max_stations = max_stations  # 0: no limit
        self.on_ingest: Callable[[], None] = lambda: None

    def cleanup(self) -> None:
        """Remove staging folders and unrecorded dataset folders that nobody can finish."""
        for tmp in self.tmp_root.glob("tmp-*"):
            if _abandoned(tmp, self.stale_s):
                shutil.rmtree(tmp, ignore_errors=True)
        with self.db.session() as s:
            known = set(s.scalars(select(Dataset.id)).all())
        for folder in self.root.iterdir():
            if folder.name not in known and _age_s(folder) > self.stale_s:
                shutil.rmtree(folder, ignore_errors=True)
        for ds_id in self.orphans():
            self.delete(ds_id)

    def orphans(self) -> list[str]:
        """Datasets an ingest stored for a network whose epoch never came to hold them (the
        process died between the two), older than ``stale_s`` (an ingest of another
        process may still be on its way)."""
        held = select(NetworkEpoch.dataset_id)
        references = select(Network.reference_dataset).where(
            Network.reference_dataset.is_not(None)  # NOT IN and a NULL match nothing
        )
        cutoff = now() - dt.timedelta(seconds=self.stale_s)
        with self.db.session() as s:
            return list(
                s.scalars(
                    select(Dataset.id).where(
                        Dataset.network_id.is_not(None),
                        Dataset.created < cutoff,
                        Dataset.id.not_in(held),
                        Dataset.id.not_in(references),
                    )
                )
            )

    def add(
        self,
        uploads: list[tuple[str, BinaryIO]],
        *,
        name: str | None,
        format: str | None,
        network_id: str | None = None,
        parsed: StationSet | None = None,
    ) -> DatasetOut:
        """Store an upload as a dataset. ``network_id``: the network whose ingest stores it
        (:meth:`cleanup` removes it if no epoch of that network came to hold it);
        ``parsed``: the stations the one file holds, when the caller wrote it (it is not
        read back)."""
        if not uploads:
            raise InvalidRequestError("no file in the form field 'files'", field="files")
        for original, _ in uploads:
            if not _printable(original) or len(original) > MAX_NAME:
                raise InvalidRequestError(
                    f"a file name must be printable text of at most {MAX_NAME} characters",
                    field="files",
                )
        if name is not None and (not _printable(name) or len(name) > MAX_NAME):
            raise InvalidRequestError(
                f"name must be printable text of at most {MAX_NAME} characters",
                field="name",
            )
        if format is not None and format not in FORMATS:
            raise InvalidRequestError(
                f"unknown format {format!r}; expected one of {FORMATS}",
                field="format",
            )
        ds_id = uuid.uuid4().hex
        tmp = self.tmp_root / f"tmp-{_OWNER}-{ds_id}"
        tmp.mkdir()
        names = [original or f"file {k}" for k, (original, _) in enumerate(uploads)]
        try:
            stored = []
            for k, (original, stream) in enumerate(uploads):
                suffix = _SAFE.sub("_", Path(original or "").suffix)[:16]
                target = tmp / f"file{k}{suffix}"
                with target.open("wb") as out:
                    shutil.copyfileobj(stream, out, CHUNK)
                stored.append(target.name)
            formats = [format or detect_format(tmp / f) for f in stored]  # each its own
            fmt = format_label(formats)
            summary = (
                _summarize([tmp / f for f in stored], formats)
                if parsed is None
                else _summary_of(parsed)
            )
            n = len(summary["ids"])
            if self.max_stations and n > self.max_stations:
                raise TooManyStationsError(
                    f"{n} stations, the limit is {self.max_stations}",
                    field="files",
                )
            final = self.root / ds_id
            tmp.replace(final)
        except GeodesyError as err:
            shutil.rmtree(tmp, ignore_errors=True)
            raise LibraryError.of(err, uploaded_names(str(err), tmp, stored, names)) from None
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        row = Dataset(
            id=ds_id,
            name=name or uploads[0][0] or ds_id,
            format=fmt,
            files=stored,
            original_names=[u[0] for u in uploads],
            summary=summary,
            network_id=network_id,
        )
        try:
            self.db.write(lambda s: s.add(row))
        except BaseException:
            shutil.rmtree(final, ignore_errors=True)
            raise
        self.on_ingest()
        return _out(row)

    def add_stations(
        self, sset: StationSet, *, name: str, network_id: str | None = None
    ) -> DatasetOut:
        """Store an inline epoch as a station CSV dataset (what an upload of it would be)."""
        buffer = io.BytesIO()
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "epoch.csv"
            write_station_csv(sset, path)
            buffer.write(path.read_bytes())
        buffer.seek(0)
        return self.add(
            [(f"{name}.csv", buffer)], name=name, format="csv", network_id=network_id, parsed=sset
        )

    def delete(self, ds_id: str) -> None:
        """Remove a dataset, its row first (a folder without a row is only clutter)."""
        self.db.write(lambda s: s.execute(sa_delete(Dataset).where(Dataset.id == ds_id)))
        shutil.rmtree(self.root / ds_id, ignore_errors=True)

    def get_row(self, ds_id: str) -> Dataset:
        with self.db.session() as s:
            row = s.get(Dataset, ds_id) if re.fullmatch(r"[0-9a-f]{32}", ds_id) else None
        if row is None:
            raise NotFoundError(f"no dataset {ds_id!r}")
        return row

    def get(self, ds_id: str) -> DatasetOut:
        return _out(self.get_row(ds_id))

    def list(self, *, offset: int = 0, limit: int | None = None) -> list[DatasetOut]:
        """Datasets, oldest first (ties by id), from ``offset``, at most ``limit``."""
        query = select(Dataset).order_by(Dataset.created, Dataset.id).offset(offset).limit(limit)
        with self.db.session() as s:
            return [_out(r) for r in s.scalars(query).all()]

    def stations(self, ds_id: str, epoch: EpochLike | None = None) -> StationSet:
        """The stations of a dataset (at ``epoch`` for a time series).

        Messages and the set's ``source`` name the uploaded files, never stored paths.
        """
        return read_dataset(self.files(ds_id), epoch)

    def files(self, ds_id: str) -> DatasetFiles:
        """Where a dataset's files are (NotFoundError for an unknown dataset)."""
        row = self.get_row(ds_id)
        return DatasetFiles(
            ds_id,
            row.name,
            self.root / ds_id,
            tuple(row.files),
            tuple(row.original_names),
            row.format,
        )

    def find_by_name(self, name: str) -> str | None:
        with self.db.session() as s:
            return s.scalars(select(Dataset.id).where(Dataset.name == name)).first()


def format_label(formats: list[str]) -> str:
    """The format of a dataset's files: one name, or them all joined by ``+`` in the
    order of the files (``pos+tenv3``), or ``mixed`` past the column's 16 characters."""
    label = "+".join(dict.fromkeys(formats))
    return label if len(label) <= 16 else "mixed"


def reading_format(label: str | None) -> str | None:
    """The ``format=`` that reads a dataset of ``label``: None (each file detected) for
    several formats."""
    return label if label in FORMATS else None


def is_time_series(label: str | None) -> bool:
    """Every file of a dataset of ``label`` is a time series (an epoch picks its record)."""
    return label is not None and all(f in TIME_SERIES_FORMATS for f in label.split("+"))


def _summarize(paths: list[Path], formats: list[str]) -> dict[str, Any]:
    if all(f in TIME_SERIES_FORMATS for f in formats):
        ids, first, last = [], [], []
        for p, fmt in zip(paths, formats, strict=True):
            site, epochs = time_series_epochs(p, format=fmt)
            ids.append(site)
            first.append(float(epochs.min()))
            last.append(float(epochs.max()))
        if len(set(ids)) != len(ids):
            raise GeodesyError(f"the time series name the same station twice: {ids}")
        return {
            "ids": ids,
            "epoch": None,
            "frame": None,
            "notes": [],
            "span": [min(first), max(last)],
        }
    return _summary_of(read_stations(paths, format=reading_format(format_label(formats))))


def _summary_of(s: StationSet) -> dict[str, Any]:
    return {"ids": list(s.ids), "epoch": s.epoch, "frame": s.frame, "notes": list(s.notes)}


def _out(row: Dataset) -> DatasetOut:
    sm = row.summary
    return DatasetOut(
        id=row.id,
        name=row.name,
        format=row.format,
        files=row.original_names,
        n_stations=len(sm["ids"]),
        station_ids=sm["ids"],
        epoch=sm["epoch"],
        frame=sm["frame"],
        created=_utc(row.created).isoformat(),
        notes=sm.get("notes", []),
    )


def _utc(when: dt.datetime) -> dt.datetime:
    """SQLite drops the time zone of stored datetimes; they are UTC."""
    return when if when.tzinfo else when.replace(tzinfo=dt.UTC)


NOT_GEOCENTRIC = (
    "the coordinates are in a local Cartesian frame (a station lies more than 50 km from "
    "the ellipsoid), so they have no longitude and latitude: GeoJSON needs ECEF input."
)


def stations_geojson(sset: StationSet) -> dict[str, Any]:
    """FeatureCollection of Points [lon, lat, h]; frame, epoch, ECEF and sigmas in properties."""
    if local_axes(sset.xyz)[1] == "xyz":
        raise NotGeocentricError(NOT_GEOCENTRIC)
    lon, lat, h = ecef2geodetic(sset.xyz)
    features = []
    for k, sid in enumerate(sset.ids):
        epoch = float(sset.epochs[k])
        features.append(
            {
                "type": "Feature",
                "geometry": {
                    "type": "Point",
                    "coordinates": [float(lon[k]), float(lat[k]), float(h[k])],
                },
                "properties": {
                    "id": sid,
                    "frame": sset.frame,
                    "epoch": epoch if np.isfinite(epoch) else None,
                    "x_m": float(sset.xyz[k, 0]),
                    "y_m": float(sset.xyz[k, 1]),
                    "z_m": float(sset.xyz[k, 2]),
                    "sigma_xyz_m": np.sqrt(np.diag(sset.cov[k])).tolist(),
                },
            }
        )
    return {"type": "FeatureCollection", "features": features}
