"""Fits of station time series (trajectories, noise, steps)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from app.schemas.common import List3, Model


class SeriesNoiseOut(Model):
    model: str = Field(description="Noise model of the fit.")
    spectral_index: float = Field(description="Power-law index kappa (-1 flicker, -2 random walk).")
    spectral_index_sigma: float = Field(description="Its standard deviation (0 when fixed).")
    powerlaw_amplitude_mm_per_yr_pow: float = Field(
        description="Power-law amplitude, mm/yr^(-kappa/4) (Williams 2003)."
    )
    white_mm: float = Field(description="White-noise standard deviation, mm.")


class SeriesComponentOut(Model):
    component: Literal["east", "north", "up"]
    parameters_mm: dict[str, float] = Field(
        description="Trajectory parameters by name (position mm, velocity mm/yr, seasonal and "
        "step terms mm), at reference_epoch."
    )
    sigmas_mm: dict[str, float] = Field(description="Their standard deviations, same units.")
    noise: SeriesNoiseOut
    log_likelihood: float = Field(description="Restricted log-likelihood of the component.")
    velocity_dof: float | None = Field(
        None,
        description="Degrees of freedom of the velocity's variance (n - p under white noise, "
        "Satterthwaite's under estimated correlated noise; null: infinite).",
    )


class SeriesStepOut(Model):
    """A step the search found (geodesy.timeseries.stepsearch.FoundStep)."""

    epoch: float = Field(description="00:00 of the day of the first record after it, decimal year.")
    statistic: float = Field(description="Its drop in the generalised residual sum of squares.")
    size_mm: List3 = Field(description="E, N, U offset, mm.")
    sigma_mm: List3 = Field(description="Their standard deviations, mm.")


class SeriesFitOut(Model):
    """The trajectory of one station (geodesy.timeseries.document.trajectory_document)."""

    station: str
    noise_model: str
    reference_epoch: float = Field(description="Epoch of the position parameters, decimal year.")
    first_epoch: float = Field(description="Decimal year.")
    last_epoch: float = Field(description="Decimal year.")
    records: int
    axes: list[str] = Field(description="Component order of every vector: east, north, up.")
    velocity_mm_per_yr: List3
    velocity_sigma_mm_per_yr: List3
    velocity_interval95_mm_per_yr: List3 = Field(
        description="Half-widths of the 95 % intervals of the velocity, mm/yr (Student's t "
        "with velocity_dof times the sigma)."
    )
    midas_velocity_mm_per_yr: List3 | None = Field(None, description="MIDAS velocity, mm/yr.")
    midas_velocity_sigma_mm_per_yr: List3 | None = None
    aic: float
    bic: float
    components: list[SeriesComponentOut]
    steps_found: list[SeriesStepOut] | None = Field(
        None, description="The steps the search found, when find_steps was asked (else null)."
    )
    step_penalty: float | None = Field(
        None, description="The statistic a found step had to exceed: 4 ln(records) (BIC)."
    )
    notes: list[str]


class SeriesFitResult(Model):
    id: str
    result: SeriesFitOut
