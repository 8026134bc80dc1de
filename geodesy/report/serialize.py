"""Plain-dict forms of the results (JSON-ready), with the field names of the service."""

from __future__ import annotations

from typing import Any

import numpy as np

from geodesy.deformation import DeformationResult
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


def _nullable(values: np.ndarray) -> list[Any]:
    """Nested lists with NaN/inf as None (JSON has no NaN)."""
    out = values.astype(object)
    out[~np.isfinite(values)] = None
    listed: list[Any] = out.tolist()
    return listed


def deformation_fields(result: DeformationResult, source_xyz: np.ndarray) -> dict[str, Any]:
    """The fields of ``geodesy analyze --json`` and of the service's analysis responses
    (JSON-ready): :func:`similarity_fields`, the global test, the detection and one record
    per station with its source position ``source_xyz`` ((n, 3) float, metres)."""
    recs, a = result.stations, result.arrays
    # one conversion per array for all stations (a per-element loop costs more than the fit)
    columns = {
        "xyz_m": np.asarray(source_xyz).tolist(),
        "residual_ecef_m": a.displacement_ecef_m.tolist(),
        "displacement_enu_m": a.displacement_enu_m.tolist(),
        "sigma_enu_m": a.sigma_enu_m.tolist(),
        "covariance_enu_m2": a.covariance_enu_m2.tolist(),
        "w_enu": _nullable(a.w_enu),
        "redundancy_enu": _nullable(a.redundancy_enu),
        "mdb_enu_m": _nullable(a.mdb_enu_m),
    }
    stations = [
        {
            "id": s.id,
            "stable": s.stable,
            "moved": s.moved,
            "significant": s.significant,
            "ellipse": vars(s.ellipse),
            "statistic": s.statistic,
            "dof": s.dof,
            "p_value": s.p_value,
            **{name: values[k] for name, values in columns.items()},
        }
        for k, s in enumerate(recs)
    ]
    return {
        **similarity_fields(result.similarity),
        "global_test": vars(result.global_test),
        "detection": result.detection,
        "decided": result.decided,
        "stable_ids": list(result.stable_ids),
        "moved_ids": list(result.moved_ids),
        "history": list(result.history),
        "axes": result.axes,
        "axis_labels": list(result.axes_labels.components),
        "stations": stations,
    }
