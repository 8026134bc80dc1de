"""POST /v1/series/fit: one station's time-series file -> its trajectory and velocities."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, UploadFile
from fastapi.responses import JSONResponse

from app.deps import JobsDep
from app.routers import now_or_queued
from app.schemas import JobOut, SeriesFitResult
from app.services.series import SeriesFitRequest
from geodesy.timeseries import SEASONAL_PERIODS_YR, TRAJECTORY_NOISE

router = APIRouter(tags=["time series"])


@router.post(
    "/series/fit",
    status_code=201,
    response_model=SeriesFitResult,
    responses={202: {"model": JobOut, "description": "Long series: queued as a job"}},
    summary="Fit a station's trajectory (velocity, seasons, steps) with time-correlated noise",
)
def post_series_fit(
    jobs: JobsDep,
    file: Annotated[
        UploadFile,
        File(
            description="One series: NGL tenv3/tenv/txyz2, PBO pos, GAGE CSV, SIO neu/xyz, "
            "JPL series, CSV."
        ),
    ],
    format: Annotated[str | None, Form(description="Format; detected when not given.")] = None,
    noise: Annotated[
        str,
        Form(description="white, powerlaw+white, flicker+white or randomwalk+white."),
    ] = TRAJECTORY_NOISE,
    periods: Annotated[
        str, Form(max_length=200, description="Seasonal periods, years, comma-separated.")
    ] = ",".join(f"{p:g}" for p in SEASONAL_PERIODS_YR),
    steps: Annotated[
        str, Form(max_length=2000, description="Epochs of offsets (ISO dates or decimal years).")
    ] = "",
    reference_epoch: Annotated[
        str | None, Form(max_length=40, description="Epoch of the position (default mid-series).")
    ] = None,
    screen_outliers: Annotated[
        bool, Form(description="Drop records beyond 3 interquartile ranges (noted).")
    ] = False,
    find_steps: Annotated[
        bool,
        Form(description="Search for undocumented steps (penalised likelihood, BIC) as well."),
    ] = False,
) -> SeriesFitResult | JSONResponse:
    req = SeriesFitRequest.from_form(
        file.filename or "series",
        file.file.read(),
        format=format,
        noise=noise,
        periods=periods,
        steps=steps,
        reference_epoch=reference_epoch,
        screen=screen_outliers,
        find_steps=find_steps,
    )
    return now_or_queued(jobs.series_fit(req))


@router.get("/series/fits/{fit_id}", response_model=SeriesFitResult, summary="A finished fit")
def get_series_fit(fit_id: str, jobs: JobsDep) -> SeriesFitResult:
    return jobs.get_series_fit(fit_id)
