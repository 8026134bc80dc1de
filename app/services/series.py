"""Series fits: one uploaded time-series file -> its trajectory (the library does the work).

The upload's text travels in the job payload, so a queued fit survives a restart of the
service like every other job; results are stored as analyses of kind ``"series"``.
"""

from __future__ import annotations

import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from app.schemas import SeriesFitOut
from app.services.datasets import MAX_NAME, uploaded_names
from app.services.errors import (
    InvalidDataError,
    InvalidRequestError,
)
from geodesy.exceptions import GeodesyError
from geodesy.timeseries import (
    NOISE_MODELS,
    SEASONAL_PERIODS_YR,
    SERIES_FORMATS,
    TRAJECTORY_NOISE,
    midas_velocity,
)
from geodesy.timeseries.document import trajectory_document
from geodesy.timeseries.velocities import SeriesOptions, fit_file

STORED_NAME = "uploaded-series-file.txt"
"""The temporary file's name: replaced by the uploaded name in messages, so it must not
be a word that messages use."""


@dataclass(frozen=True)
class SeriesFitRequest:
    """What a fit needs: the file (name and text) and the options (strings as posted)."""

    filename: str
    text: str
    format: str | None = None
    noise: str = TRAJECTORY_NOISE
    periods_yr: tuple[float, ...] = SEASONAL_PERIODS_YR
    steps: tuple[str, ...] = ()
    reference_epoch: str | None = None
    screen_outliers: bool = False
    find_steps: bool = False

    @classmethod
    def from_form(
        cls,
        filename: str,
        content: bytes,
        *,
        format: str | None,
        noise: str,
        periods: str,
        steps: str,
        reference_epoch: str | None,
        screen: bool,
        find_steps: bool = False,
    ) -> SeriesFitRequest:
        """Checked form fields (InvalidRequestError naming the field)."""
        if not filename.isprintable() or len(filename) > MAX_NAME:
            raise InvalidRequestError("the file name must be printable text", field="file")
        if format is not None and format not in SERIES_FORMATS:
            raise InvalidRequestError(
                f"unknown series format {format!r}; expected one of {SERIES_FORMATS}",
                field="format",
            )
        if noise not in NOISE_MODELS:
            raise InvalidRequestError(f"noise: expected one of {NOISE_MODELS}", field="noise")
        try:
            period_values = tuple(float(p) for p in periods.split(",") if p.strip())
        except ValueError:
            raise InvalidRequestError("periods: comma-separated years", field="periods") from None
        try:
            text = content.decode("utf-8")
        except UnicodeDecodeError:
            raise InvalidDataError(f"{filename}: not UTF-8 text", field="file") from None
        return cls(
            filename=filename,
            text=text,
            format=format,
            noise=noise,
            periods_yr=period_values,
            steps=tuple(s.strip() for s in steps.split(",") if s.strip()),
            reference_epoch=reference_epoch,
            screen_outliers=screen,
            find_steps=find_steps,
        )

    def payload(self) -> dict[str, Any]:
        """The request as JSON-ready fields (a job's payload)."""
        return asdict(self)

    @classmethod
    def from_payload(cls, payload: dict[str, Any]) -> SeriesFitRequest:
        """The request back from :meth:`payload` (JSON turned its tuples into lists)."""
        return cls(
            **{
                **payload,
                "periods_yr": tuple(payload["periods_yr"]),
                "steps": tuple(payload["steps"]),
            }
        )

    def records(self) -> int:
        """The number of lines: a cheap bound on the records, to choose now or later."""
        return self.text.count("\n")


def fit_series(req: SeriesFitRequest) -> SeriesFitOut:
    """Read and fit the series of ``req``; the errors name the uploaded file and line."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / STORED_NAME
        path.write_text(req.text)
        options = SeriesOptions(
            format=req.format,
            noise=req.noise,  # type: ignore[arg-type]
            periods_yr=req.periods_yr,
            steps=req.steps,  # epochs only: no path of this machine is read
            reference_epoch=req.reference_epoch,
            screen_outliers=req.screen_outliers,
            find_steps=req.find_steps,
        )
        try:
            series, fit, search = fit_file(path, options)
            try:
                midas = midas_velocity(series, steps=fit.steps)
            except GeodesyError:
                midas = None  # shorter than a year: the document says null
        except GeodesyError as err:
            detail = uploaded_names(str(err), Path(tmp), [STORED_NAME], [req.filename])
            raise InvalidDataError(detail, error=type(err).__name__) from None
    return SeriesFitOut.model_validate(trajectory_document(fit, midas, search))
