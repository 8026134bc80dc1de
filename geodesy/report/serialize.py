"""Plain-dict form of a similarity result, with the field names of the Python result."""

from __future__ import annotations

from typing import Any

import numpy as np

from geodesy.similarity import PARAMETER_NAMES, SimilarityResult


def similarity_fields(sim: SimilarityResult) -> dict[str, Any]:
    """The fields the CLI's ``--json`` and the service's response share (JSON-ready).

    ``covariance``/``sigmas``, the angle's sigma and the centroid-form covariance are
    the ones ``sim.uncertainty`` names (a priori, or scaled by the variance factor).
    """
    factor = sim.reported_factor
    cov = sim.reported_covariance
    angle_sigma = sim.rotation_angle_sigma_deg * np.sqrt(factor)
    return {
        "method": sim.method,
        "model": sim.model,
        "uncertainty": sim.uncertainty,
        "covariance_model": sim.covariance_model,
        "parameter_names": list(PARAMETER_NAMES),
        "parameters": sim.parameters.tolist(),
        "translation": sim.translation.tolist(),
        "scale": sim.scale,
        "scale_change_ppb": sim.scale_change_ppb,
        "rotation_matrix": sim.rotation_matrix.tolist(),
        "rotation_vector_mas": sim.rotation_vector_mas.tolist(),
        "rotation_axis": sim.rotation_axis.tolist(),
        "rotation_angle_deg": sim.rotation_angle_deg,
        "rotation_angle_sigma_deg": float(angle_sigma) if np.isfinite(angle_sigma) else None,
        "covariance": cov.tolist(),
        "sigmas": np.sqrt(np.diag(cov)).tolist(),
        "centroid": sim.centroid.tolist(),
        "centroid_displacement": sim.centroid_displacement.tolist(),
        "centroid_form_parameters": sim.centroid_form_parameters.tolist(),
        "centroid_form_covariance": (factor * sim.centroid_form_covariance).tolist(),
        "cost": sim.cost,
        "dof": sim.dof,
        "variance_factor": sim.variance_factor,
        "iterations": sim.iterations,
        "converged": sim.converged,
        "cost_trace": list(sim.cost_trace),
        "proj_pipeline": sim.to_proj_pipeline(),
    }
