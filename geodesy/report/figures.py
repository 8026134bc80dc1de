"""Report figures: PNG bytes, ready to embed.

Figures are :class:`matplotlib.figure.Figure` objects drawn straight to memory
(no pyplot, no global backend switch, nothing left open), so that importing the
report never changes the matplotlib state of the caller.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib import rc_context
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse as EllipsePatch
from matplotlib.text import Text
from matplotlib.ticker import MaxNLocator
from scipy.signal import lombscargle

from geodesy._typing import FloatArray
from geodesy.deformation import DeformationResult
from geodesy.frames import AxesLabels, ecef2enu_matrix, ecef2geodetic
from geodesy.monitoring import StationSeries, Thresholds
from geodesy.similarity import PARAMETER_NAMES
from geodesy.timeseries import TimeSeries, Trajectory

DPI = 110


def _png(fig: Figure) -> bytes:
    """The figure as PNG bytes, every text drawn as it is: a station id such as
    ``S$\\frac{$`` is a name, not mathtext (which failed on it, and no report was written)."""
    for text in fig.findobj(Text):
        text.set_parse_math(False)
    buf = io.BytesIO()
    with rc_context({"text.parse_math": False}):  # the tick labels, made while drawing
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
    disp = result.arrays.displacement_enu_m[:, :2]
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
    up = 1e3 * result.arrays.displacement_enu_m[:, 2]
    sig = 1e3 * result.arrays.sigma_enu_m[:, 2]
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
    gaps = {
        name: np.maximum(np.asarray(trace) - final, 1e-18 * final) for name, trace in traces.items()
    }
    return _per_iteration(
        gaps, "iteration (from the identity)", "J - J_min", "Convergence of the iterative methods"
    )


def cancellation(with_conditioning: Sequence[float], without: Sequence[float]) -> bytes:
    """|J_k / J_ref - 1| per iteration with and without conditioning (seed 001, Table 3);
    ``J_ref`` is the last conditioned value."""
    ref = with_conditioning[-1]
    gaps = {
        label: np.maximum(np.abs(np.asarray(trace) / ref - 1.0), 1e-17)
        for label, trace in (("conditioned", with_conditioning), ("raw coordinates", without))
    }
    return _per_iteration(
        gaps,
        "iteration (Gauss-Newton from the identity)",
        "|J_k / J_final - 1|",
        "Cancellation: J per iteration with and without conditioning",
        eps_line=True,
    )


def _per_iteration(
    curves: Mapping[str, FloatArray],
    xlabel: str,
    ylabel: str,
    title: str,
    *,
    eps_line: bool = False,
) -> bytes:
    """Curves against the iteration number on a log axis (with ``eps_line``, the
    precision of a double as a dotted line)."""
    fig = Figure(figsize=(7, 3.5))
    ax = fig.subplots()
    for label, y in curves.items():
        ax.semilogy(range(len(y)), y, "o-", label=label)
    if eps_line:
        ax.axhline(np.finfo(float).eps, color="k", lw=0.5, ls=":", label="double precision")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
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


@dataclass(frozen=True)
class StationTrack:
    """A station's position in the network's datum and where its reference expects it.

    Attributes
    ----------
    position_mm : (m, 3) ndarray
        At the series' epochs: the expected position plus the deviation, mm from the
        expected position at the first epoch.
    expected_epochs_yr : (q,) ndarray
        Decimal years.
    expected_mm, expected_sigma_mm : (q, 3) ndarray
        The expected position (mm, same origin) and its standard deviations (mm).
    """

    position_mm: FloatArray
    expected_epochs_yr: FloatArray
    expected_mm: FloatArray
    expected_sigma_mm: FloatArray


K95 = 1.96
"""Half-width of a 95 % band in sigmas (a normal)."""


def station_series(
    series: StationSeries,
    thresholds: Thresholds,
    axes: AxesLabels,
    *,
    track: StationTrack | None = None,
    training_yr: tuple[float, float] | None = None,
) -> bytes:
    """A station's series: with ``track``, its position per component with the expected
    position and its 95 % band, then its deviation from it against the levels (the
    horizontal magnitude, the vertical component), points coloured by state, the
    training window shaded, the levels labelled; without, the deviations alone, per
    component with 1-sigma bands."""
    t, d, s = series.epochs_yr, series.displacement_mm, series.sigma_mm
    colours = [STATE_COLOURS[state] for state in series.states]
    if training_yr is None and any(state == "training" for state in series.states):
        inside = t[np.array([state == "training" for state in series.states])]
        training_yr = (float(inside.min()), float(inside.max()))
    th = thresholds
    if track is None:
        fig = Figure(figsize=(7, 4.8))
        panels = list(fig.subplots(3, 1, sharex=True))
        for k, ax in enumerate(panels):
            ax.fill_between(t, d[:, k] - s[:, k], d[:, k] + s[:, k], color="#99bbdd", alpha=0.5)
            ax.plot(t, d[:, k], "-", color="#557799", lw=0.6)
            ax.scatter(t, d[:, k], c=colours, s=6, zorder=3)
            warning, alarm = (
                (th.horizontal_warning_mm, th.horizontal_alarm_mm)
                if k < 2
                else (th.vertical_warning_mm, th.vertical_alarm_mm)
            )
            _levels(ax, [(warning, "warning"), (alarm, "alarm")], symmetric=True)
            _limits(ax, d[:, k], alarm)
            ax.set_ylabel(f"{axes.names[k]} [mm]", fontsize=8)
        title = f"{series.station}: deviation from its reference (1-sigma band)"
    else:
        fig = Figure(figsize=(7, 8.2))
        panels = list(fig.subplots(5, 1, sharex=True, height_ratios=[1, 1, 1, 0.8, 0.8]))
        te, x, sx = track.expected_epochs_yr, track.expected_mm, track.expected_sigma_mm
        for k, ax in enumerate(panels[:3]):
            ax.fill_between(te, x[:, k] - K95 * sx[:, k], x[:, k] + K95 * sx[:, k],
                            color="#99aacc", alpha=0.35, lw=0)  # fmt: skip
            ax.plot(te, x[:, k], "-", color="#333333", lw=0.9)
            ax.scatter(t, track.position_mm[:, k], c=colours, s=5, zorder=3)
            ax.set_ylabel(f"{axes.names[k]} [mm]", fontsize=8)
            # the bulk of the points and the band set the range (not one wild day)
            p = track.position_mm[:, k]
            lo = min(np.nanpercentile(p, 0.5), np.min(x[:, k] - K95 * sx[:, k]))
            hi = max(np.nanpercentile(p, 99.5), np.max(x[:, k] + K95 * sx[:, k]))
            pad = 0.1 * (hi - lo or 1.0)
            ax.set_ylim(lo - pad, hi + pad)
        horizontal = np.hypot(d[:, 0], d[:, 1])
        for ax, values, levels, symmetric, label in (
            (panels[3], horizontal, th.horizontal_warning_mm, False, "horizontal"),
            (panels[4], d[:, 2], th.vertical_warning_mm, True, f"d{axes.names[2]}"),
        ):
            alarm = th.horizontal_alarm_mm if ax is panels[3] else th.vertical_alarm_mm
            ax.scatter(t, values, c=colours, s=5, zorder=3)
            ax.axhline(0.0, color="#999999", lw=0.6)
            _levels(ax, [(levels, "warning"), (alarm, "alarm")], symmetric=symmetric)
            _limits(ax, values, alarm, symmetric=symmetric)
            ax.set_ylabel(f"{label} [mm]", fontsize=8)
        title = (
            f"{series.station}: position with its expected position (line, 95 % band); "
            "below, the deviation from it against the levels"
        )
    for ax in panels:
        if training_yr is not None:
            ax.axvspan(*training_yr, color="#eeeaf2", zorder=0)
        ax.grid(alpha=0.3)
    if training_yr is not None:
        panels[0].text(training_yr[0], 1.0, " training", transform=panels[0].get_xaxis_transform(),
                       va="top", fontsize=7, color="#76688a")  # fmt: skip
    panels[-1].set_xlabel("epoch [decimal year]")
    panels[-1].set_xlim(*_epoch_range(t, training_yr))
    panels[-1].ticklabel_format(axis="x", useOffset=False, style="plain")
    panels[0].set_title(title, fontsize=9)
    return _png(fig)


MIN_PAD_YR = 15 / 365.25
"""Least margin (a fortnight) either side of a series' epochs on its time axis."""


def _epoch_range(t: FloatArray, training_yr: tuple[float, float] | None) -> tuple[float, float]:
    """The time axis: the epochs (and the training window) with a margin of 5 % of their
    span, at least :data:`MIN_PAD_YR`; a single epoch got matplotlib's 5 % of the year
    itself (1900-2100 for a network of two epochs)."""
    ends = [float(np.min(t)), float(np.max(t)), *(training_yr or ())]
    lo, hi = min(ends), max(ends)
    pad = max(0.05 * (hi - lo), MIN_PAD_YR)
    return lo - pad, hi + pad


def _levels(ax, levels: Sequence[tuple[float, str]], *, symmetric: bool) -> None:
    """Dashed level lines, each labelled with its name and value at the right."""
    for value, name in levels:
        for sign in (-1, 1) if symmetric else (1,):
            ax.axhline(sign * value, color=STATE_COLOURS[name], lw=0.8, ls="--")
        ax.text(1.0, value, f"{name} {value:g} mm ", transform=ax.get_yaxis_transform(),
                ha="right", va="bottom", fontsize=6.5, color=STATE_COLOURS[name])  # fmt: skip


def _limits(ax, values: FloatArray, alarm: float, *, symmetric: bool = True) -> None:
    """The levels and the bulk of the points set the range: one outlier day (a sigma of
    metres in a real series) must not flatten the rest."""
    bulk = float(np.nanpercentile(np.abs(values), 99.5)) if len(values) else 0.0
    limit = 1.3 * max(alarm, bulk)
    ax.set_ylim(-limit if symmetric else -0.05 * limit, limit)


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
