"""Stored datasets: atomic upload, summaries, stations as JSON or GeoJSON."""

from __future__ import annotations

import datetime as dt
import re
import shutil
import uuid
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from sqlalchemy import select

from app.db import Database, Dataset
from app.errors import ProblemError
from app.schemas import DatasetOut
from geodesy.epochs import EpochLike
from geodesy.exceptions import GeodesyError
from geodesy.frames import ecef2geodetic, local_axes
from geodesy.io import (
    FORMATS,
    TIME_SERIES_FORMATS,
    detect_format,
    read_stations,
    time_series_epochs,
)
from geodesy.stations import StationSet

CHUNK = 1 << 20
_SAFE = re.compile(r"[^A-Za-z0-9._-]")


class DatasetStore:
    """Datasets under ``<data_dir>/datasets/<id>/``; rows in the database.

    An upload is written to ``<data_dir>/tmp-<id>/``, parsed, then renamed into
    place and only then recorded: a crash leaves at most a temporary folder (or a
    folder without a row), both removed by :meth:`cleanup` at start.
    """

    def __init__(self, db: Database, data_dir: Path) -> None:
        self.db = db
        self.root = data_dir.resolve() / "datasets"
        self.tmp_root = data_dir.resolve()
        self.root.mkdir(parents=True, exist_ok=True)

    def cleanup(self) -> None:
        for tmp in self.tmp_root.glob("tmp-*"):
            shutil.rmtree(tmp, ignore_errors=True)
        with self.db.session() as s:
            known = set(s.scalars(select(Dataset.id)).all())
        for folder in self.root.iterdir():
            if folder.name not in known:
                shutil.rmtree(folder, ignore_errors=True)

    def add(
        self, uploads: list[tuple[str, BinaryIO]], *, name: str | None, format: str | None
    ) -> DatasetOut:
        if not uploads:
            raise ProblemError(
                422, "Invalid request", "no file in the form field 'files'", field="files"
            )
        if format is not None and format not in FORMATS:
            raise ProblemError(
                422,
                "Invalid request",
                f"unknown format {format!r}; expected one of {FORMATS}",
                field="format",
            )
        ds_id = uuid.uuid4().hex
        tmp = self.tmp_root / f"tmp-{ds_id}"
        tmp.mkdir()
        try:
            stored = []
            for k, (original, stream) in enumerate(uploads):
                suffix = _SAFE.sub("_", Path(original or "").suffix)[:16]
                target = tmp / f"file{k}{suffix}"
                with target.open("wb") as out:
                    shutil.copyfileobj(stream, out, CHUNK)
                stored.append(target.name)
            fmt = format or detect_format(tmp / stored[0])
            summary = _summarize([tmp / f for f in stored], fmt)
            final = self.root / ds_id
            tmp.replace(final)
        except GeodesyError as err:
            shutil.rmtree(tmp, ignore_errors=True)
            detail = str(err).replace(str(tmp) + "/", "")
            for k, (original, _) in enumerate(uploads):
                detail = re.sub(rf"\bfile{k}[^\s,:]*", original or f"file {k}", detail)
            raise ProblemError(422, "Invalid data", detail, error=type(err).__name__) from None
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
        )
        try:
            with self.db.session.begin() as s:
                s.add(row)
        except BaseException:
            shutil.rmtree(final, ignore_errors=True)
            raise
        return _out(row)

    def get_row(self, ds_id: str) -> Dataset:
        with self.db.session() as s:
            row = s.get(Dataset, ds_id) if re.fullmatch(r"[0-9a-f]{32}", ds_id) else None
        if row is None:
            raise ProblemError(404, "Not found", f"no dataset {ds_id!r}")
        return row

    def get(self, ds_id: str) -> DatasetOut:
        return _out(self.get_row(ds_id))

    def list(self) -> list[DatasetOut]:
        with self.db.session() as s:
            return [_out(r) for r in s.scalars(select(Dataset).order_by(Dataset.created)).all()]

    def stations(self, ds_id: str, epoch: EpochLike | None = None) -> StationSet:
        row = self.get_row(ds_id)
        paths = [self.root / ds_id / f for f in row.files]
        if row.format in TIME_SERIES_FORMATS and epoch is None:
            raise ProblemError(
                422,
                "Invalid request",
                f"dataset {ds_id} is a time series: give an epoch",
                field="epoch",
            )
        try:
            sset = read_stations(paths, format=row.format, epoch=epoch)
        except GeodesyError as err:
            raise ProblemError(
                422,
                "Invalid data",
                str(err).replace(str(self.root / ds_id) + "/", ""),
                error=type(err).__name__,
            ) from None
        return sset

    def find_by_name(self, name: str) -> str | None:
        with self.db.session() as s:
            return s.scalars(select(Dataset.id).where(Dataset.name == name)).first()


def _summarize(paths: list[Path], fmt: str) -> dict[str, Any]:
    if fmt in TIME_SERIES_FORMATS:
        ids, first, last = [], [], []
        for p in paths:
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
    s = read_stations(paths, format=fmt)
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
        raise ProblemError(422, "Not geocentric", NOT_GEOCENTRIC)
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
