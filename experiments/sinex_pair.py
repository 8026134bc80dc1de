"""The real SINEX pair of ``data/sinex/``: which European stations moved in 259 days.

Run: ``.venv/bin/python experiments/sinex_pair.py`` (about 10 s); prints the README's
tables of the section "Full covariance" in Markdown.

``BKG08457.SNX`` (IfAG, GPS week 845, 1996-03-20) and ``COE08827.SNX`` (CODE, week
882, 1996-12-04) are two weekly Bernese solutions with their full covariance, 13
stations in common, each constrained to a-priori values at a few stations (KOSG,
MADR, WETT in one; KOSG, MADR, TROM, WTZR in the other). Every combination of

* the a-priori constraints kept (the files as they are) or removed
  (:func:`geodesy.io.remove_constraints`),
* ``covariance="full"`` or ``"blocks"``,
* each detection method,

is analysed with the default options otherwise (covariances absolute, alpha 5 %).
The expected motion over the 0.71 years is that of the stations' plates relative to
Eurasia: zero for the stations on stable Eurasia, North America relative to Eurasia
for REYK from the ITRF2014 plate motion model (Altamimi et al. 2017, Table 1:
EURA and NOAM rotation poles), and from the literature for ANKR (the Anatolian block,
about 20 mm/yr westward relative to Eurasia near Ankara; McClusky et al. 2000,
Reilinger et al. 2006) and MATE (Adria, about 3-4 mm/yr north-east).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geodesy import AnalysisOptions, DeformationResult, analyze_deformation
from geodesy.frames import ecef2enu_matrix, ecef2geodetic
from geodesy.io import read_stations
from geodesy.pairing import EpochPair, pair_epochs

DATA = Path(__file__).resolve().parents[1] / "data" / "sinex"
FROM, TO = DATA / "BKG08457.SNX", DATA / "COE08827.SNX"
DETECTIONS = ("none", "exclusion", "robust", "combinatorial")
COVARIANCES = ("full", "blocks")
CONSTRAINTS = ("keep", "remove")
MAS = np.pi / 180 / 3.6e6  # rad
PMM_MAS_PER_YR = {  # ITRF2014-PMM (Altamimi et al. 2017, Table 1), wx, wy, wz
    "EURA": np.array([-0.085, -0.531, 0.770]),
    "NOAM": np.array([0.024, -0.694, -0.063]),
}


@dataclass(frozen=True)
class Case:
    """One analysis of the pair."""

    constraints: str
    covariance: str
    detection: str
    result: DeformationResult


def pair(constraints: str) -> EpochPair:
    """The 13 common stations, epoch 1 = BKG (1996-03), epoch 2 = COE (1996-12)."""
    return pair_epochs(
        read_stations(FROM, constraints=constraints), read_stations(TO, constraints=constraints)
    )


def cases() -> list[Case]:
    """Every combination of constraints, covariance model and detection."""
    out = []
    for constraints in CONSTRAINTS:
        p = pair(constraints)
        for covariance in COVARIANCES:
            for detection in DETECTIONS:
                options = AnalysisOptions(covariance=covariance, detection=detection)
                out.append(Case(constraints, covariance, detection, p.analyze(options)))
    return out


def expected_enu_mm(p: EpochPair) -> dict[str, np.ndarray]:
    """Motion relative to stable Eurasia over the pair's interval, E/N/U mm (NaN: unknown)."""
    dt = float(np.mean(p.target.epochs - p.source.epochs))
    lon, lat, _ = ecef2geodetic(p.source.xyz)
    R = ecef2enu_matrix(lon, lat)
    omega = (PMM_MAS_PER_YR["NOAM"] - PMM_MAS_PER_YR["EURA"]) * MAS  # rad/yr
    out = {}
    for a, sid in enumerate(p.source.ids):
        if sid == "REYK":
            out[sid] = R[a] @ np.cross(omega, p.source.xyz[a]) * dt * 1e3
        elif sid in ("ANKR", "MATE"):
            out[sid] = np.full(3, np.nan)
        else:
            out[sid] = np.zeros(3)
    return out


def _decisions(all_cases: list[Case]) -> list[str]:
    rows = [
        "| constraints | covariance | detection | final global test | decided | moved |",
        "|---|---|---|---|---|---|",
    ]
    for c in all_cases:
        g = c.result.global_test
        rows.append(
            f"| {c.constraints} | {c.covariance} | {c.detection} | "
            f"{g.distribution} = {g.statistic:.1f}, p = {g.p_value:.3g} | "
            f"{'yes' if c.result.decided else 'no'} | {', '.join(c.result.moved_ids) or '-'} |"
        )
    return rows


def _parameters(all_cases: list[Case]) -> list[str]:
    fits = [c for c in all_cases if c.detection == "none"]
    head = " | ".join(f"{c.constraints}, {c.covariance}" for c in fits)
    rows = [f"| all 13 stations | {head} |", "|---" * (len(fits) + 1) + "|"]
    names = ("tx [m]", "ty [m]", "tz [m]", "rx [mas]", "ry [mas]", "rz [mas]", "scale [ppb]")
    for k, name in enumerate(names):
        digits = 4 if k < 3 else 3
        cells = [
            f"{c.result.similarity.parameters[k]:.{digits}f} ± "
            f"{c.result.similarity.sigmas[k]:.{digits}f}"
            for c in fits
        ]
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    for k, axis in enumerate("XYZ"):
        cells = [
            f"{c.result.similarity.centroid_displacement[k] * 1e3:.2f} ± "
            f"{c.result.similarity.centroid_displacement_sigma[k] * 1e3:.2f}"
            for c in fits
        ]
        rows.append(f"| centroid d{axis} [mm] | " + " | ".join(cells) + " |")
    cells = [
        f"{c.result.global_test.statistic:.1f} (p = {c.result.global_test.p_value:.2g})"
        for c in fits
    ]
    rows.append("| 2J ~ chi2(32) | " + " | ".join(cells) + " |")
    return rows


def _stations(
    all_cases: list[Case], constraints: str, expected: dict[str, np.ndarray]
) -> list[str]:
    pick = {
        c.covariance: c.result
        for c in all_cases
        if c.constraints == constraints and c.detection == "exclusion"
    }
    rows = [
        "| station | expected E/N [mm] | "
        + " | ".join(f"{c}: E/N/U ± sigma [mm] | T (p)" for c in COVARIANCES)
        + " |",
        "|---|---|---|---|---|---|",
    ]
    for sid, exp in expected.items():
        cells = []
        for covariance in COVARIANCES:
            s = pick[covariance].station(sid)
            m, sd = s.motion_enu_m * 1e3, s.motion_sigma_enu_m * 1e3
            flag = " **M**" if s.moved else ""
            cells.append(
                "/".join(f"{v:.1f}" for v in m) + " ± " + "/".join(f"{v:.1f}" for v in sd) + flag
            )
            cells.append(f"{s.statistic:.1f} ({s.p_value:.2g})")
        e = "?" if np.isnan(exp[0]) else f"{exp[0]:.1f}/{exp[1]:.1f}"
        rows.append(f"| {sid} | {e} | {cells[0]} | {cells[1]} | {cells[2]} | {cells[3]} |")
    return rows


def _sensitivity(factors: tuple[float, ...] = (1.0, 4.0, 25.0, 100.0, 400.0)) -> list[str]:
    """Stations exclusion flags when both epochs' covariances are k times larger."""
    p = pair("remove")
    src_cov, tgt_cov = p.covariances
    rows = [
        "| variance factor k (sigma x sqrt k) | "
        + " | ".join(f"{c}: final test, moved" for c in COVARIANCES)
        + " |",
        "|---|---|---|",
    ]
    for k in factors:
        cells = []
        for covariance in COVARIANCES:
            r = analyze_deformation(
                p.source.xyz,
                p.target.xyz,
                k * src_cov,
                k * tgt_cov,
                ids=p.source.ids,
                options=AnalysisOptions(covariance=covariance),
            )
            g = r.global_test
            cells.append(
                f"{g.distribution} = {g.statistic:.1f}, p = {g.p_value:.2g}; "
                f"{', '.join(r.moved_ids) or '-'}"
            )
        rows.append(f"| {k:g} | " + " | ".join(cells) + " |")
    return rows


def main() -> None:
    all_cases = cases()
    expected = expected_enu_mm(pair("keep"))
    print("Decisions\n")
    print("\n".join(_decisions(all_cases)))
    print(
        "\nParameters of the fit of all 13 stations (position-vector convention, a-priori sigmas)\n"
    )
    print("\n".join(_parameters(all_cases)))
    for constraints in CONSTRAINTS:
        print(f"\nStations, exclusion, constraints {constraints} (motion relative to the others)\n")
        print("\n".join(_stations(all_cases, constraints, expected)))
    print("\nExclusion with the covariances scaled by k (constraints removed)\n")
    print("\n".join(_sensitivity()))


if __name__ == "__main__":
    main()
