"""Report figures: PNG bytes, ready to embed.

Figures are :class:`matplotlib.figure.Figure` objects drawn straight to memory
(no pyplot, no global backend switch, nothing left open), so that importing the
report never changes the matplotlib state of the caller.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse as EllipsePatch
from matplotlib.ticker import MaxNLocator
from scipy.signal import lombscargle

from geodesy.deformation import DeformationResult
from geodesy.frames import AxesLabels, ecef2enu_matrix, ecef2geodetic
from geodesy.monitoring import StationSeries, Thresholds
from geodesy.similarity import PARAMETER_NAMES
from geodesy.timeseries import TimeSeries, Trajectory

DPI = 110


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight")
    return buf.getvalue()


def plan(result: DeformationResult, source_xyz: np.ndarray) -> tuple[bytes, float]:
    """Station plan (East/North, m, about the centroid) with horizontal displacement arrows and
    95 % ellipses, both exaggerated; returns the PNG and the exaggeration factor."""
    centre = source_xyz.mean(axis=0)
    # the analysis decided the axes; the centroid of a wide network lies deep below the
    # ellipsoid, so it must not decide again
    if result.axes == "enu":
        lon, lat, _ = ecef2geodetic(centre[None])
        R = ecef2enu_matrix(lon, lat)[0]
    else:
        R = np.eye(3)
    en = (source_xyz - centre) @ R.T
    disp = np.array([s.displacement_enu_m[:2] for s in result.stations])
    extent = max(float(np.ptp(en[:, 0])), float(np.ptp(en[:, 1])), 1.0)
    largest = max(float(np.abs(disp).max()), 1e-6)
    # the largest arrow drawn at about 15 % of the network size, with a 1-2-5 factor
    target = 0.15 * extent / largest
    decade = 10 ** np.floor(np.log10(target))
    exaggeration = max(f * decade for f in (1, 2, 5) if f * decade <= target)
    fig = Figure(figsize=(7, 6))
    ax = fig.subplots()
    for k, s in enumerate(result.stations):
        colour = "tab:red" if s.moved else "tab:blue"
        x, y = en[k, 0], en[k, 1]
        dx, dy = exaggeration * disp[k]
        ax.plot(x, y, "o", color=colour, ms=5)
        ax.annotate(
            "",
            xy=(x + dx, y + dy),
            xytext=(x, y),
            arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.5},
        )
        e = s.ellipse
        ax.add_patch(
            EllipsePatch(
                (x + dx, y + dy),
                2 * exaggeration * e.semi_major_95_m,
                2 * exaggeration * e.semi_minor_95_m,
                angle=90.0 - e.azimuth_deg,
                fill=False,
                color=colour,
                lw=1.0,
            )
        )
        ax.text(x, y, f"  {s.id}", fontsize=9, va="center")
    ax.set_aspect("equal")
    east, north, _ = result.axes_labels.names
    ax.set_xlabel(f"{east} of the centroid [m]")
    ax.set_ylabel(f"{north} of the centroid [m]")
    ax.set_title(f"Horizontal displacements and 95 % ellipses (x{exaggeration:g}); red: moved")
    ax.grid(alpha=0.3)
    ax.autoscale_view()
    return _png(fig), float(exaggeration)


def vertical(result: DeformationResult) -> bytes:
    """Bar chart of the Up displacements (mm) with 1-sigma and 95 % error bars."""
    ids = [s.id for s in result.stations]
    up = np.array([1e3 * s.displacement_enu_m[2] for s in result.stations])
    sig = np.array([1e3 * s.sigma_enu_m[2] for s in result.stations])
    colours = ["tab:red" if s.moved else "tab:blue" for s in result.stations]
    fig = Figure(figsize=(7, 3.5))
    ax = fig.subplots()
    ax.bar(ids, up, color=colours, alpha=0.7)
    ax.errorbar(ids, up, yerr=1.96 * sig, fmt="none", ecolor="k", capsize=4, label="95 %")
    ax.errorbar(ids, up, yerr=sig, fmt="none", ecolor="0.4", capsize=8, lw=2, label="1 sigma")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_ylabel(f"{result.axes_labels.names[2]} displacement [mm]")
    ax.set_title("Vertical displacements relative to the stable-set similarity")
    ax.legend()
    return _png(fig)


def convergence(traces: Mapping[str, Sequence[float]]) -> bytes:
    """J - J_final per iteration for every method (log scale)."""
    final = min(min(t) for t in traces.values())
    fig = Figure(figsize=(7, 3.5))
    ax = fig.subplots()
    for name, trace in traces.items():
        gap = np.maximum(np.asarray(trace) - final, 1e-18 * final)
        ax.semilogy(range(len(trace)), gap, "o-", label=name)
    ax.set_xlabel("iteration (from the identity)")
    ax.set_ylabel("J - J_min")
    ax.set_title("Convergence of the iterative methods")
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    return _png(fig)


def cancellation(with_conditioning: Sequence[float], without: Sequence[float]) -> bytes:
    """|J_k / J_ref - 1| per iteration with and without conditioning (seed 001, Table 3);
    ``J_ref`` is the last conditioned value."""
    ref = with_conditioning[-1]
    fig = Figure(figsize=(7, 3.5))
    ax = fig.subplots()
    for label, trace in (("conditioned", with_conditioning), ("raw coordinates", without)):
        t = np.asarray(trace)
        rel = np.maximum(np.abs(t / ref - 1.0), 1e-17)
        ax.semilogy(range(len(t)), rel, "o-", label=label)
    ax.axhline(np.finfo(float).eps, color="k", lw=0.5, ls=":", label="double precision")
    ax.set_xlabel("iteration (Gauss-Newton from the identity)")
    ax.set_ylabel("|J_k / J_final - 1|")
    ax.set_title("Cancellation: J per iteration with and without conditioning")
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    return _png(fig)


def time_series(epochs: np.ndarray, parameters: np.ndarray, sigmas: np.ndarray) -> bytes:
    """The 7 parameters against epoch with 1-sigma bands."""
    order = np.argsort(epochs)
    t, p, s = epochs[order], parameters[order], sigmas[order]
    fig = Figure(figsize=(7, 12))
    axes = fig.subplots(7, 1, sharex=True)
    for k, (ax, name) in enumerate(zip(axes, PARAMETER_NAMES, strict=True)):
        ax.fill_between(t, p[:, k] - s[:, k], p[:, k] + s[:, k], alpha=0.3)
        ax.plot(t, p[:, k], ".-", lw=1)
        ax.set_ylabel(name, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("epoch [decimal year]")
    axes[-1].ticklabel_format(axis="x", useOffset=False, style="plain")
    axes[0].set_title("Transformation parameters per epoch (1-sigma bands)")
    return _png(fig)


STATE_COLOURS = {
    "ok": "#22aa77",
    "moved": "#3377cc",
    "warning": "#ee9900",
    "alarm": "#dd3333",
    "no_data": "#999999",
    "training": "#9988aa",
    "no_model": "#555555",
}
"""Colour of each monitoring state (as on the dashboard)."""


def station_series(series: StationSeries, thresholds: Thresholds, axes: AxesLabels) -> bytes:
    """A station's displacement series, one panel per component, 1-sigma band, points
    coloured by state, and the warning/alarm levels (horizontal levels on the first two
    components, vertical on the third)."""
    t, d, s = series.epochs_yr, series.displacement_mm, series.sigma_mm
    colours = [STATE_COLOURS[state] for state in series.states]
    training = np.array([state == "training" for state in series.states], dtype=bool)
    fig = Figure(figsize=(7, 4.8))
    panels = fig.subplots(3, 1, sharex=True)
    for k, ax in enumerate(panels):
        horizontal = k < 2
        warning = thresholds.horizontal_warning_mm if horizontal else thresholds.vertical_warning_mm
        alarm = thresholds.horizontal_alarm_mm if horizontal else thresholds.vertical_alarm_mm
        if training.any():  # the reference model's training window, shaded
            ax.axvspan(t[training].min(), t[training].max(), color="#eeeaf2", zorder=0)
        ax.fill_between(t, d[:, k] - s[:, k], d[:, k] + s[:, k], color="#99bbdd", alpha=0.5)
        ax.plot(t, d[:, k], "-", color="#557799", lw=0.6)
        ax.scatter(t, d[:, k], c=colours, s=6, zorder=3)
        for level, colour in ((warning, STATE_COLOURS["warning"]), (alarm, STATE_COLOURS["alarm"])):
            for sign in (-1, 1):
                ax.axhline(sign * level, color=colour, lw=0.8, ls="--")
        # the levels and the bulk of the points set the range: one outlier day (a
        # sigma of metres in a real series) must not flatten the rest
        bulk = np.nanpercentile(np.abs(d[:, k]), 99.5) if len(t) else 0.0
        limit = 1.3 * max(alarm, bulk)
        ax.set_ylim(-limit, limit)
        ax.set_ylabel(f"{axes.names[k]} [mm]", fontsize=8)
        ax.grid(alpha=0.3)
    panels[-1].set_xlabel("epoch [decimal year]")
    panels[-1].ticklabel_format(axis="x", useOffset=False, style="plain")
    panels[0].set_title(
        f"{series.station}: displacement from its reference (1-sigma band; dashed: warning "
        "and alarm levels; shaded: training window)",
        fontsize=9,
    )
    return _png(fig)


def trajectory(series: TimeSeries, fit: Trajectory) -> bytes:
    """A station's series with its trajectory (left: E, N, U in mm, the model on a fine
    grid) and the power spectrum of the residuals (right: Lomb-Scargle, mm^2/cpy on
    log-log axes, with the slope of the fitted spectral index for comparison).

    With power-law noise the trajectory starts at the first record (the noise is zero
    there, :mod:`geodesy.timeseries.noise`), so the data may wander away from it by the
    noise's own excursions; the model is not shifted to the data."""
    t = series.epochs
    grid = np.linspace(t[0], t[-1], 2000)
    model, _ = fit.predict(grid)
    fig = Figure(figsize=(10, 7))
    panels = fig.subplots(3, 2, gridspec_kw={"width_ratios": [2.2, 1]}, sharex="col")
    span = t[-1] - t[0]
    freq = np.geomspace(1.0 / span, 0.5 * 365.25, 400)  # cycles per year, up to Nyquist
    for k, (left, right) in enumerate(panels):
        comp = fit.components[k]
        left.plot(t, series.enu_m[:, k] * 1e3, ".", ms=1.5, color="#557799")
        left.plot(grid, model[:, k] * 1e3, "-", color="#dd3333", lw=1)
        left.set_ylabel(f"{comp.component} [mm]", fontsize=8)
        left.grid(alpha=0.3)
        r = comp.residuals_m * 1e3
        power = lombscargle(t, r - r.mean(), 2 * np.pi * freq, normalize=False)
        # periodogram as a one-sided density: 2 P dt, dt = span / n years per record
        psd = 2 * power * span / len(r)
        right.loglog(freq, psd, lw=0.7, color="#557799")
        slope = freq**comp.noise.kappa
        right.loglog(
            freq, slope * np.median(psd[:40]) / np.median(slope[:40]), "--", color="#dd3333", lw=1
        )
        right.set_ylabel("mm^2/cpy", fontsize=8)
        right.grid(alpha=0.3, which="both")
        right.text(
            0.97,
            0.95,
            f"index {comp.noise.kappa:.2f}",
            transform=right.transAxes,
            ha="right",
            va="top",
            fontsize=8,
            color="#dd3333",
        )
    panels[-1][0].set_xlabel("epoch [decimal year]")
    panels[-1][0].ticklabel_format(axis="x", useOffset=False, style="plain")
    panels[-1][0].xaxis.set_major_locator(MaxNLocator(6))
    panels[-1][1].set_xlabel("frequency [cycles per year]")
    v, sd = fit.velocity_mm_per_yr, fit.velocity_sigma_mm_per_yr
    panels[0][0].set_title(
        f"{series.station}: {fit.noise_model}; velocity E {v[0]:.2f} +- {sd[0]:.2f}, "
        f"N {v[1]:.2f} +- {sd[1]:.2f}, U {v[2]:.2f} +- {sd[2]:.2f} mm/yr",
        fontsize=9,
    )
    return _png(fig)
