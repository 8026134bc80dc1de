"""The report of two epochs: computed once, rendered as self-contained HTML or as Markdown.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, replace

import numpy as np

from geodesy.deformation import DeformationResult
from geodesy.exceptions import ConvergenceError
from geodesy.options import AnalysisOptions, EstimationOptions, Method
from geodesy.pairing import EpochPair
from geodesy.report import figures, page
from geodesy.report.text import LABELS, format_deformation_report
from geodesy.similarity import PARAMETER_NAMES

TRACE_METHODS: tuple[Method, ...] = ("gauss_newton", "gauss_helmert", "modified_gauss_helmert")
TRACE_ITERATIONS = 10


@dataclass(frozen=True)
class ReportContent:
    """Everything a report shows."""

    title: str
    source_name: str
    target_name: str
    analysis: DeformationResult
    source_xyz: np.ndarray
    traces: dict[str, tuple[float, ...]]  # J per iteration from the identity, conditioned
    raw_trace: tuple[float, ...]  # the same for Gauss-Newton on raw coordinates
    notes: tuple[str, ...]


def _trace(
    pair: EpochPair, options: EstimationOptions, method: Method, conditioning: bool
) -> tuple[float, ...] | None:
    """J per iteration from the identity, ``TRACE_ITERATIONS`` iterations, the rest as given."""
    traced = replace(
        options,
        method=method,
        initial="identity",
        conditioning=conditioning,
        tol=0.0,
        max_iter=TRACE_ITERATIONS,
    )
    try:
        r = pair.estimate(traced)
    except ConvergenceError as err:
        return None if err.result is None else err.result.cost_trace
    return r.cost_trace


def build_report(
    pair: EpochPair,
    options: AnalysisOptions | None = None,
    *,
    source_name: str,
    target_name: str,
) -> ReportContent:
    """Run the analysis with ``options`` and the convergence traces for a report.

    The traces (seed 001, Table 3) run every iterative method from the identity,
    with and without conditioning, and the other estimation options as given.
    """
    options = options or AnalysisOptions()
    s, t = pair.source, pair.target
    analysis = pair.analyze(options)
    notes = [*s.notes, *t.notes, *pair.notes]
    traces: dict[str, tuple[float, ...]] = {}
    for m in TRACE_METHODS:
        trace = _trace(pair, options.estimation, m, True)
        if trace is None:
            notes.append(f"{m} diverged from the identity; its trace is not shown.")
        else:
            traces[m] = trace
    raw = _trace(pair, options.estimation, "gauss_newton", False) or ()
    return ReportContent(
        f"Deformation {source_name} -> {target_name}",
        source_name,
        target_name,
        analysis,
        s.xyz,
        traces,
        tuple(raw),
        tuple(notes),
    )


def _model_sentence(a: DeformationResult) -> str:
    axes = a.axes_labels
    return (
        "Model: target = scale * R @ source + translation (position-vector convention, "
        f"{axes.frame} metres); source = epoch 1 (from), target = epoch 2 (to). "
        "Displacements are relative to the similarity of the stable set, in "
        f"{axes.described(axes.report_order)}."
    )


def _station_head(a: DeformationResult) -> list[str]:
    comps = a.axes_labels.report_components
    return [
        "station",
        "flags",
        *(f"{c} [mm]" for c in comps),
        f"95 % ellipse a / b [mm] @ {a.axes_labels.azimuth}",
        "test T (dof)",
        "p",
    ]


def _station_rows(a: DeformationResult) -> list[list[str]]:
    order = list(a.axes_labels.report_order)
    rows = []
    for s in a.stations:
        d, sd = 1e3 * s.displacement_enu_m[order], 1e3 * s.sigma_enu_m[order]
        flag = ("moved " if s.moved else "") + ("significant" if s.significant else "")
        rows.append(
            [
                s.id,
                flag.strip() or "-",
                *(f"{v:.2f} ± {sv:.2f}" for v, sv in zip(d, sd, strict=True)),
                f"{1e3 * s.ellipse.semi_major_95_m:.2f} / "
                f"{1e3 * s.ellipse.semi_minor_95_m:.2f} @ {s.ellipse.azimuth_deg:.0f}°",
                f"{s.statistic:.2f} ({s.dof:.0f})",
                f"{s.p_value:.3g}",
            ]
        )
    return rows


def _parameter_rows(a: DeformationResult) -> list[list[str]]:
    sim = a.similarity
    mb = np.sqrt(np.diag(sim.centroid_form_covariance))
    rows = [
        [LABELS[n], f"{v:.6f}", f"{s:.6f}", f"{sa:.6f}"]
        for n, v, s, sa in zip(
            PARAMETER_NAMES, sim.parameters, sim.sigmas, sim.sigmas_aposteriori, strict=True
        )
    ]
    rows += [
        [
            f"centroid d{ax} [m] (Molodensky-Badekas)",
            f"{v:.6f}",
            f"{s:.6f}",
            f"{s * np.sqrt(sim.variance_factor):.6f}",
        ]
        for ax, v, s in zip("XYZ", sim.centroid_displacement, mb[:3], strict=True)
    ]
    return rows


PARAMETER_HEAD = ["parameter", "value", "sigma a priori", "sigma a posteriori"]


def _summary_rows(a: DeformationResult) -> list[list[str]]:
    g, sim = a.global_test, a.similarity
    return [
        [
            "global test",
            f"{g.distribution} = {g.statistic:.4f} (critical {g.critical_value:.4f}), "
            f"p = {g.p_value:.4g}: {'passed' if g.passed else 'FAILED'}",
        ],
        ["variance factor 2J/dof", f"{g.variance_factor:.4f}"],
        ["decision", "decided" if a.decided else "UNDECIDABLE"],
        ["stable stations", ", ".join(a.stable_ids)],
        ["moved stations", ", ".join(a.moved_ids) or "none"],
        ["estimator / model", f"{sim.method} / {sim.model}, {sim.iterations} iterations"],
        [
            "rotation axis, angle",
            f"({', '.join(f'{v:.8f}' for v in sim.rotation_axis)}), "
            f"{sim.rotation_angle_deg:.9f}° ± {sim.rotation_angle_sigma_deg:.9f}°",
        ],
        ["PROJ pipeline", sim.to_proj_pipeline()],
    ]


def render_html(c: ReportContent) -> str:
    """One self-contained HTML page (figures embedded as PNG data URIs).

    A small script records on load whether every image decoded and whether a script
    error occurred, in ``body[data-check]`` (used by tools/screenshot_report.py).
    """
    a = c.analysis
    plan_png, exaggeration = figures.plan(a, c.source_xyz)
    parts = [
        f"<p>{html.escape(_model_sentence(a))}</p>",
        "<h2>Tests and decision</h2>",
        page.table(["", ""], _summary_rows(a)),
        "<h2>Plan</h2>",
        page.img(plan_png, f"station plan, arrows x{exaggeration:g}"),
        "<h2>Vertical</h2>",
        page.img(figures.vertical(a), "vertical displacements"),
        "<h2>Stations</h2>",
        page.table(_station_head(a), _station_rows(a)),
        "<h2>Parameters</h2>",
        page.table(PARAMETER_HEAD, _parameter_rows(a)),
        "<h2>Convergence</h2>",
        page.img(figures.convergence(c.traces), "convergence of every method"),
        "<h2>Cancellation</h2>",
        "<p>J per iteration from the identity, computed in conditioned coordinates (centred, "
        "scaled, displacement form) and on raw ECEF coordinates as in seed 001, Table 3.</p>",
        page.img(
            figures.cancellation(c.traces.get("gauss_newton", c.raw_trace), c.raw_trace),
            "cancellation",
        ),
        "<h2>History</h2>" + page.items("ol", a.history),
    ]
    if c.notes:
        parts.append("<h2>Notes</h2>" + page.items("ul", c.notes))
    return page.document(c.title, parts)


def _md_table(head: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows]
    return "\n".join(out)


def render_markdown(c: ReportContent) -> str:
    """The report's tables in Markdown (the figures are in the HTML report)."""
    a = c.analysis
    trace_rows = [[m, ", ".join(f"{j:.15g}" for j in t)] for m, t in c.traces.items()]
    trace_rows.append(
        ["gauss_newton, raw coordinates", ", ".join(f"{j:.15g}" for j in c.raw_trace)]
    )
    parts = [
        f"# {c.title}",
        "",
        _model_sentence(a),
        "",
        "## Tests and decision",
        "",
        _md_table(["", ""], _summary_rows(a)),
        "",
        "## Stations",
        "",
        _md_table(_station_head(a), _station_rows(a)),
        "",
        "## Parameters",
        "",
        _md_table(PARAMETER_HEAD, _parameter_rows(a)),
        "",
        "## J per iteration from the identity",
        "",
        _md_table(["method", "J"], trace_rows),
        "",
        "## History",
        "",
        *[f"1. {h}" for h in a.history],
        "",
    ]
    if c.notes:
        parts += ["## Notes", "", *[f"- {n}" for n in c.notes], ""]
    return "\n".join(parts)


def render_text(c: ReportContent) -> str:
    """The terminal form: the HELMR1-style page of :func:`format_deformation_report`."""
    return format_deformation_report(c.analysis, title=c.title)
