"""Velocities of the real series in ``data/timeseries/`` under each noise model and MIDAS.

Run: ``.venv/bin/python experiments/series_velocities.py`` (a few minutes); prints the
README's table: E/N/U velocity with its sigma (mm/yr) for ``white``, ``flicker+white``,
``powerlaw+white`` and MIDAS, and the estimated spectral indices. Annual and
semi-annual terms are fitted; MXTM gets a step at the 2017-09-19 Puebla earthquake.
"""

from __future__ import annotations

from pathlib import Path

from geodesy.timeseries import fit_trajectory, midas_velocity, read_series

DATA = Path(__file__).resolve().parents[1] / "data" / "timeseries"
STATIONS = {
    "LHAS.tenv3": (),
    "MXTM.NA.tenv3": ("2017-09-19",),
    "P156.pbo.final_igs08.pos": (),
}
MODELS = ("white", "flicker+white", "powerlaw+white")


def _cell(v, s) -> str:
    return " / ".join(f"{a:.2f} ± {b:.2f}" for a, b in zip(v, s, strict=True))


def main() -> None:
    print("| station | years | method | E / N / U velocity ± sigma (mm/yr) | index E / N / U |")
    print("|---|---|---|---|---|")
    for name, steps in STATIONS.items():
        s = read_series(DATA / name)
        years = s.epochs[-1] - s.epochs[0]
        for model in MODELS:
            f = fit_trajectory(s, noise=model, steps=steps)
            kappa = (
                " / ".join(f"{c.noise.kappa:.2f}" for c in f.components)
                if model != "white"
                else "-"
            )
            cell = _cell(f.velocity_mm_per_yr, f.velocity_sigma_mm_per_yr)
            print(f"| {s.station} | {years:.1f} | {model} | {cell} | {kappa} |")
        m = midas_velocity(s, steps=steps)
        cell = _cell(m.velocity_mm_per_yr, m.velocity_sigma_mm_per_yr)
        print(f"| {s.station} | {years:.1f} | MIDAS | {cell} | - |")


if __name__ == "__main__":
    main()
