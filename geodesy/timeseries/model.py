"""The trajectory model of a station and its fitted values: the terms (position, velocity,
seasons, steps, post-seismic decay), the design matrix, the noise models, the results."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.stats

from geodesy._typing import FloatArray
from geodesy.epochs import EpochLike, parse_epoch
from geodesy.timeseries.noise import RecordPrecision, one_blas_thread
from geodesy.timeseries.prediction import conditional_powerlaw
from geodesy.timeseries.series import days_since_first
from geodesy.timeseries.toeplitz import DAY_YR

NoiseModel = Literal["white", "powerlaw+white", "flicker+white", "randomwalk+white"]


NOISE_MODELS: tuple[NoiseModel, ...] = (
    "white",
    "powerlaw+white",
    "flicker+white",
    "randomwalk+white",
)


TRAJECTORY_NOISE: NoiseModel = "powerlaw+white"
"""The noise model of a trajectory fit unless told otherwise (:func:`fit_trajectory`, the
step search, ``geodesy series``, ``POST /v1/series/fit``)."""

SEASONAL_PERIODS_YR: tuple[float, ...] = (1.0, 0.5)
"""The periods of the seasonal terms unless told otherwise: annual and semi-annual (yr)."""


FIXED_INDEX = {"flicker+white": -1.0, "randomwalk+white": -2.0}


@dataclass(frozen=True)
class Postseismic:
    """A post-seismic decay term: epoch (decimal year), kind, time constant (years)."""

    epoch: float
    tau_yr: float
    kind: Literal["log", "exp"] = "log"


@dataclass(frozen=True)
class NoiseEstimate:
    """The noise of one component: spectral index and amplitudes.

    ``powerlaw_amplitude`` is in mm/yr^(-kappa/4) (Williams 2003), ``white_mm`` in mm.
    """

    model: str
    kappa: float
    powerlaw_amplitude: float
    white_mm: float
    kappa_sigma: float = 0.0
    """Standard deviation of ``kappa`` from the curvature of the profile likelihood
    (0 where the index is fixed)."""

    @property
    def variances_m2(self) -> tuple[float, float]:
        """``(a, b)``: the variance of one day's power-law increment and the white
        variance, m^2 (the parameters of :mod:`geodesy.timeseries.noise`)."""
        a = (self.powerlaw_amplitude * 1e-3) ** 2 * DAY_YR ** (-self.kappa / 2.0)
        return a, (self.white_mm * 1e-3) ** 2


@dataclass(frozen=True)
class ComponentFit:
    """The trajectory of one component: parameters (m, m/yr) and their covariance."""

    component: str
    names: tuple[str, ...]
    parameters: FloatArray
    covariance: FloatArray
    noise: NoiseEstimate
    log_likelihood: float
    residuals_m: FloatArray
    velocity_dof: float = float("inf")
    """Degrees of freedom of the velocity's variance: ``n - p`` under white noise (its
    variance factor is estimated), Satterthwaite's ``2 / Var(log V)`` under estimated
    correlated noise; the 95 % interval is Student's t with them."""

    @property
    def sigmas(self) -> FloatArray:
        return np.sqrt(np.diag(self.covariance))


@dataclass(frozen=True)
class Trajectory:
    """A fitted trajectory of a station (three components)."""

    station: str
    reference_epoch: float
    periods_yr: tuple[float, ...]
    steps: tuple[float, ...]
    postseismic: tuple[Postseismic, ...]
    components: tuple[ComponentFit, ComponentFit, ComponentFit]
    epochs: FloatArray
    noise_model: str
    notes: tuple[str, ...] = field(default=())

    @property
    def velocity_mm_per_yr(self) -> FloatArray:
        """E, N, U velocity (3,), mm/yr."""
        return np.array([c.parameters[1] for c in self.components]) * 1e3

    @property
    def velocity_sigma_mm_per_yr(self) -> FloatArray:
        """Standard deviations (3,) of :attr:`velocity_mm_per_yr`, mm/yr."""
        return np.array([c.sigmas[1] for c in self.components]) * 1e3

    @property
    def velocity_interval95_mm_per_yr(self) -> FloatArray:
        """Half-widths (3,) of the 95 % intervals of :attr:`velocity_mm_per_yr`, mm/yr:
        Student's t with :attr:`ComponentFit.velocity_dof` times the sigma (1.96 sigma
        when the noise is known, a little more when it is estimated)."""
        dof = np.array([c.velocity_dof for c in self.components])
        return scipy.stats.t.ppf(0.975, dof) * self.velocity_sigma_mm_per_yr

    @property
    def n_parameters(self) -> int:
        """Trajectory parameters of one component plus its noise parameters."""
        noise = {"white": 0, "powerlaw+white": 3, "flicker+white": 2, "randomwalk+white": 2}
        return len(self.components[0].names) + noise[self.noise_model]

    @property
    def log_likelihood(self) -> float:
        return float(sum(c.log_likelihood for c in self.components))

    @property
    def aic(self) -> float:
        return 2 * 3 * self.n_parameters - 2 * self.log_likelihood

    @property
    def bic(self) -> float:
        n = len(self.epochs)
        return 3 * self.n_parameters * np.log(n) - 2 * self.log_likelihood

    def design(self, epochs: FloatArray) -> FloatArray:
        """The design matrix (n, p) of :attr:`ComponentFit.names` at ``epochs``."""
        return design_matrix(
            np.asarray(epochs, dtype=float),
            self.reference_epoch,
            self.periods_yr,
            self.steps,
            self.postseismic,
        )

    def predict(self, epochs: Sequence[EpochLike] | FloatArray) -> tuple[FloatArray, FloatArray]:
        """Where the station is expected at ``epochs``, past or future: E, N, U positions
        (n, 3), m, in the series' frame of displacements, and their prediction
        covariance (n, 3, 3), m^2 (components independent).

        Under ``"white"`` noise this is the trajectory with its parameters' covariance.
        Under power-law noise the records also tell where the power law has wandered:
        the prediction adds its conditional expectation and the covariance its
        conditional variance, which grows away from the records
        (:mod:`geodesy.timeseries.prediction`). The white noise of a new record is not
        included: compare a record with the prediction by adding its own covariance.
        """
        t = np.array([parse_epoch(e) for e in np.atleast_1d(np.asarray(epochs, dtype=object))])
        A = self.design(t)
        X = self.design(self.epochs)
        days = days_since_first(self.epochs)
        target_days = days_since_first(np.concatenate([self.epochs[:1], t]))[1:]
        pos = np.empty((len(t), 3))
        cov = np.zeros((len(t), 3, 3))
        for k, c in enumerate(self.components):
            pos[:, k] = A @ c.parameters
            if c.noise.model == "white":
                cov[:, k, k] = np.einsum("ni,ij,nj->n", A, c.covariance, A)
                continue
            a, b = c.noise.variances_m2
            with one_blas_thread():  # as the fit runs (see there)
                mean, variance = conditional_powerlaw(
                    c.noise.kappa, a, b, days, c.residuals_m, X, c.covariance, target_days, A,
                    self._precisions[k],
                )  # fmt: skip
            pos[:, k] += mean
            cov[:, k, k] = variance
        return pos, cov

    @functools.cached_property
    def _precisions(self) -> tuple[RecordPrecision | None, ...]:
        """``Cov(y)^-1`` of each component's records under its noise (None: white), kept:
        every prediction of this trajectory needs the same ones."""
        days = days_since_first(self.epochs)
        return tuple(
            None
            if c.noise.model == "white"
            else RecordPrecision.of(c.noise.kappa, *c.noise.variances_m2, days)
            for c in self.components
        )

    def as_dict(self) -> dict[str, Any]:
        """The trajectory as JSON-ready values (lists, floats; a non-finite degrees of
        freedom or index sigma as None, which strict JSON has no number for);
        :meth:`from_dict` reads it back, predictions included, digit for digit."""
        return {
            "station": self.station,
            "reference_epoch": self.reference_epoch,
            "periods_yr": list(self.periods_yr),
            "steps": list(self.steps),
            "postseismic": [dataclasses.asdict(p) for p in self.postseismic],
            "epochs": self.epochs.tolist(),
            "noise_model": self.noise_model,
            "notes": list(self.notes),
            "components": [
                {
                    "component": c.component,
                    "names": list(c.names),
                    "parameters": c.parameters.tolist(),
                    "covariance": c.covariance.tolist(),
                    "noise": {
                        **dataclasses.asdict(c.noise),
                        "kappa_sigma": _finite(c.noise.kappa_sigma),
                    },
                    "log_likelihood": c.log_likelihood,
                    "residuals_m": c.residuals_m.tolist(),
                    "velocity_dof": _finite(c.velocity_dof),
                }
                for c in self.components
            ],
        }

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Trajectory:
        """The trajectory :meth:`as_dict` gave."""
        comps = [
            ComponentFit(
                c["component"],
                tuple(c["names"]),
                np.array(c["parameters"], dtype=float),
                np.array(c["covariance"], dtype=float),
                NoiseEstimate(**{**c["noise"], "kappa_sigma": _number(c["noise"]["kappa_sigma"])}),
                float(c["log_likelihood"]),
                np.array(c["residuals_m"], dtype=float),
                _number(c["velocity_dof"], float("inf")),
            )
            for c in values["components"]
        ]
        return cls(
            values["station"],
            float(values["reference_epoch"]),
            tuple(values["periods_yr"]),
            tuple(values["steps"]),
            tuple(Postseismic(**p) for p in values["postseismic"]),
            (comps[0], comps[1], comps[2]),
            np.array(values["epochs"], dtype=float),
            values["noise_model"],
            tuple(values["notes"]),
        )


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _number(x: float | None, missing: float = float("nan")) -> float:
    return missing if x is None else float(x)


def design_matrix(
    t: FloatArray,
    reference_epoch: float,
    periods_yr: Sequence[float],
    steps: Sequence[float],
    postseismic: Sequence[Postseismic],
) -> FloatArray:
    """Columns: 1, t - t_ref (years), sin/cos of each period, steps, post-seismic terms."""
    dt = t - reference_epoch
    cols = [np.ones_like(t), dt]
    for P in periods_yr:
        w = 2 * np.pi * (t - reference_epoch) / P
        cols += [np.sin(w), np.cos(w)]
    cols += [(t >= s).astype(float) for s in steps]
    for p in postseismic:
        after = np.clip(t - p.epoch, 0.0, None)
        cols.append(np.log1p(after / p.tau_yr) if p.kind == "log" else -np.expm1(-after / p.tau_yr))
    return np.column_stack(cols)


def parameter_names(
    periods_yr: Sequence[float], steps: Sequence[float], postseismic: Sequence[Postseismic]
) -> tuple[str, ...]:
    names = ["position_m", "velocity_m_per_yr"]
    for P in periods_yr:
        names += [f"sin_{P:g}yr_m", f"cos_{P:g}yr_m"]
    names += [f"step_{s:.4f}_m" for s in steps]
    names += [f"{p.kind}_{p.epoch:.4f}_tau{p.tau_yr:g}yr_m" for p in postseismic]
    return tuple(names)
