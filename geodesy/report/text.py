"""Plain-text report of a similarity estimate."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from geodesy.deformation import DeformationResult
from geodesy.similarity import PARAMETER_NAMES, SimilarityResult

UNCERTAINTY_WORDS = {"apriori": "a-priori", "aposteriori": "a-posteriori"}
LABELS = {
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
        f"conditioning {'on' if r.conditioned else 'off'}, covariances: "
        + (
            "full (correlations between stations and epochs)"
            if r.covariance_model == "full"
            else "per-station 3x3 blocks"
        ),
        "model: target = scale * R @ source + t (position-vector convention, ECEF metres;"
        " source = epoch 1 'from', target = epoch 2 'to')",
        "",
        f"{'parameter':<20}{'value':>22}{'sigma a priori':>18}{'sigma a posteriori':>20}",
    ]
    for name, value, s0, s1 in zip(
        PARAMETER_NAMES, r.parameters, r.sigmas, r.sigmas_aposteriori, strict=True
    ):
        lines.append(f"{LABELS[name]:<20}{value:>22.6f}{s0:>18.6f}{s1:>20.6f}")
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


def format_deformation_report(
    result: DeformationResult, *, title: str = "Deformation analysis"
) -> str:
    """A plain-text page in the layout of Bernese HELMR1: residuals N/E/U (or X/Y/Z) in mm.

    Flags: ``M`` moved (outside the stable set), ``*`` significant station test.
    """
    r, sim, gt = result, result.similarity, result.global_test
    axes = r.axes_labels
    order = list(axes.report_order)
    h2, h1, v = (c.upper() for c in axes.report_components)
    lines = [
        title,
        "=" * len(title),
        f"detection {r.detection}, alpha {r.alpha:g}, MDB power {r.power:g}, "
        f"estimator {sim.method}, model {sim.model}",
        "",
        "GLOBAL TEST (stable set)",
        f"  {gt.distribution} = {gt.statistic:.4f}, critical value {gt.critical_value:.4f}, "
        f"p = {gt.p_value:.4g}: {'passed' if gt.passed else 'FAILED'}",
        f"  variance factor 2J/dof = {gt.variance_factor:.4f}",
        f"  decision: {'decided' if r.decided else 'UNDECIDABLE (see history)'}",
        f"  stable stations: {', '.join(r.stable_ids)}",
        f"  moved stations:  {', '.join(r.moved_ids) or 'none'}",
        "",
        f"RESIDUALS IN {axes.described(axes.report_order).upper()} [mm], relative to the "
        "stable-set similarity;",
        "  flags: M moved (outside the stable set), * station test significant;",
        f"  T: station test statistic; ell95: 95 % {axes.horizontal} ellipse semi-axes; "
        f"az: {axes.azimuth} [deg]",
        f"  {'NUM':>3} {'NAME':<8} {'FLG':<3} {h2:>9} {h1:>9} {v:>9}   "
        f"{'s' + h2:>6} {'s' + h1:>6} {'s' + v:>6}  {'T':>9} {'dof':>3} {'p':>9}  "
        f"{'ell95 a/b [mm]':>14} {'az':>5}",
    ]
    for k, s in enumerate(r.stations, start=1):
        flag = ("M" if s.moved else "") + ("*" if s.significant else "")
        a, b, c = 1e3 * s.displacement_enu_m[order]
        sa, sb, sc = 1e3 * s.sigma_enu_m[order]
        ell = s.ellipse
        lines.append(
            f"  {k:>3} {s.id:<8} {flag:<3} {a:>9.2f} {b:>9.2f} {c:>9.2f}   {sa:>6.2f} {sb:>6.2f} "
            f"{sc:>6.2f}  {s.statistic:>9.2f} {s.dof:>3.0f} {s.p_value:>9.3g}  "
            f"{1e3 * ell.semi_major_95_m:>6.2f}/{1e3 * ell.semi_minor_95_m:<7.2f} "
            f"{ell.azimuth_deg:>5.1f}"
        )
    stable = np.array([s.displacement_enu_m for s in r.stations if s.stable])
    rms = 1e3 * np.sqrt(np.mean(stable**2, axis=0))[order]
    lines += [
        f"  {'RMS / COMPONENT (stable)':<24} {rms[0]:>9.2f} {rms[1]:>9.2f} {rms[2]:>9.2f}",
        "",
        f"NUMBER OF PARAMETERS    {3 * len(r.stable_ids) - sim.dof}",
        f"NUMBER OF COORDINATES   {3 * len(r.stable_ids)}",
        f"NUMBER OF ITERATIONS    {sim.iterations}",
        "",
        f"PARAMETERS (stable set; {UNCERTAINTY_WORDS[sim.uncertainty]} sigmas)",
    ]
    for name, value, sigma in zip(
        PARAMETER_NAMES, sim.parameters, sim.reported_sigmas, strict=True
    ):
        lines.append(f"  {LABELS[name]:<20}{value:>18.6f} +- {sigma:.6f}")
    mb_sigma = np.sqrt(sim.reported_factor * np.diag(sim.centroid_form_covariance))[:3]
    lines += ["  centroid form (Molodensky-Badekas), translation of the network centre [mm]:"]
    for axis, value, sigma in zip("XYZ", sim.centroid_displacement, mb_sigma, strict=True):
        lines.append(f"    d{axis} {1e3 * value:>10.2f} +- {1e3 * sigma:.2f}")
    lines += ["", "HISTORY"] + [f"  {h}" for h in r.history]
    return "\n".join(lines) + "\n"
