"""The trajectory of a station as a JSON-ready document (what the CLI's ``--json`` prints
and the service's ``POST /v1/series/fit`` returns): mm, mm/yr, decimal years, E/N/U."""

from __future__ import annotations

import math
from typing import Any

from geodesy.timeseries.midas import MidasVelocity
from geodesy.timeseries.model import Trajectory
from geodesy.timeseries.series import ENU
from geodesy.timeseries.stepsearch import StepSearch


def trajectory_document(
    fit: Trajectory, midas: MidasVelocity | None, search: StepSearch | None = None
) -> dict[str, Any]:
    """The trajectory as JSON-ready fields (mm, mm/yr, decimal years); with the steps a
    search found (``steps_found``, ``step_penalty``) when it ran, else those are null."""
    comps = []
    for c in fit.components:
        p = dict(zip(c.names, (c.parameters * 1e3).tolist(), strict=True))
        s = dict(zip(c.names, (c.sigmas * 1e3).tolist(), strict=True))
        comps.append(
            {
                "component": c.component,
                "parameters_mm": p,
                "sigmas_mm": s,
                "noise": {
                    "model": c.noise.model,
                    "spectral_index": c.noise.kappa,
                    "spectral_index_sigma": c.noise.kappa_sigma,
                    "powerlaw_amplitude_mm_per_yr_pow": c.noise.powerlaw_amplitude,
                    "white_mm": c.noise.white_mm,
                },
                "log_likelihood": c.log_likelihood,
                "velocity_dof": c.velocity_dof if math.isfinite(c.velocity_dof) else None,
            }
        )
    return {
        "station": fit.station,
        "noise_model": fit.noise_model,
        "reference_epoch": fit.reference_epoch,
        "first_epoch": float(fit.epochs[0]),
        "last_epoch": float(fit.epochs[-1]),
        "records": len(fit.epochs),
        "axes": list(ENU),
        "velocity_mm_per_yr": fit.velocity_mm_per_yr.tolist(),
        "velocity_sigma_mm_per_yr": fit.velocity_sigma_mm_per_yr.tolist(),
        "velocity_interval95_mm_per_yr": fit.velocity_interval95_mm_per_yr.tolist(),
        "midas_velocity_mm_per_yr": None if midas is None else midas.velocity_mm_per_yr.tolist(),
        "midas_velocity_sigma_mm_per_yr": (
            None if midas is None else midas.velocity_sigma_mm_per_yr.tolist()
        ),
        "aic": fit.aic,
        "bic": fit.bic,
        "components": comps,
        "steps_found": None
        if search is None
        else [
            {
                "epoch": st.epoch,
                "statistic": st.statistic,
                "size_mm": st.size_mm.tolist(),
                "sigma_mm": st.sigma_mm.tolist(),
            }
            for st in search.steps
        ],
        "step_penalty": None if search is None else search.penalty,
        "notes": list(fit.notes),
    }
