"""Plain-text report of a similarity estimate."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from geodesy.similarity import PARAMETER_NAMES, SimilarityResult

_LABELS = {
    "tx_m": "tx [m]",
    "ty_m": "ty [m]",
    "tz_m": "tz [m]",
    "rx_mas": "rx [mas]",
    "ry_mas": "ry [mas]",
    "rz_mas": "rz [mas]",
    "scale_change_ppb": "scale change [ppb]",
}


def format_similarity_report(
    result: SimilarityResult, ids: Sequence[str], *, title: str = "Similarity estimate"
) -> str:
    """A plain-text page describing ``result``.

    Parameters
    ----------
    result : SimilarityResult
    ids : sequence of str
        Station ids in the order of the result's residuals.
    title : str
        First line of the report.

    Returns
    -------
    str
    """
    r = result
    lines = [
        title,
        "=" * len(title),
        f"method {r.method}, {len(ids)} stations, {r.dof} degrees of freedom, "
        f"conditioning {'on' if r.conditioned else 'off'}",
        "model: target = scale * R @ source + t (position-vector convention, ECEF metres;"
        " source = epoch 1 'from', target = epoch 2 'to')",
        "",
        f"{'parameter':<20}{'value':>22}{'sigma a priori':>18}{'sigma a posteriori':>20}",
    ]
    for name, value, s0, s1 in zip(
        PARAMETER_NAMES, r.parameters, r.sigmas, r.sigmas_aposteriori, strict=True
    ):
        lines.append(f"{_LABELS[name]:<20}{value:>22.6f}{s0:>18.6f}{s1:>20.6f}")
    lines += [
        "",
        f"scale                 {r.scale:.12f}",
        f"rotation axis         ({r.rotation_axis[0]:.10f}, {r.rotation_axis[1]:.10f}, "
        f"{r.rotation_axis[2]:.10f})",
        f"rotation angle        {r.rotation_angle_deg:.9f} deg "
        f"+- {r.rotation_angle_sigma_deg:.9f} deg",
        "",
        "network centroid displacement (Molodensky-Badekas point = source centroid)",
    ]
    for axis, value, sigma in zip(
        "XYZ", r.centroid_displacement, r.centroid_displacement_sigma, strict=True
    ):
        lines.append(f"  d{axis}  {1e3 * value:>10.2f} mm  +- {1e3 * sigma:.2f} mm")
    lines += [
        "",
        f"cost J (covariances as given)  {r.cost:.15g}",
        f"variance factor 2J/dof         {r.variance_factor:.6f}",
        f"iterations                     {r.iterations} "
        f"({'converged' if r.converged else 'NOT converged'})",
        "J per iteration                " + ", ".join(f"{j:.15g}" for j in r.cost_trace),
        "",
        "residuals target - transformed source [mm]",
        f"  {'station':<10}{'dX':>10}{'dY':>10}{'dZ':>10}{'|d|':>10}",
    ]
    for sid, e in zip(ids, 1e3 * r.residuals, strict=True):
        lines.append(
            f"  {sid:<10}{e[0]:>10.2f}{e[1]:>10.2f}{e[2]:>10.2f}{np.linalg.norm(e):>10.2f}"
        )
    lines += ["", "PROJ pipeline (pyproj.Transformer.from_pipeline):", "  " + r.to_proj_pipeline()]
    return "\n".join(lines) + "\n"
