"""Seed 001 Table 3 and 4 on the Istanbul network: J per iteration, with and without conditioning.

Run: ``.venv/bin/python experiments/istanbul_table3.py``. J is printed in the seed's
unit (covariances in 1e-8 m^2, i.e. 1e-8 times our J) with 16 significant digits.
"""

from __future__ import annotations

from pathlib import Path

from geodesy import ConvergenceError, SimilarityResult, estimate_similarity
from geodesy.io import read_station_csv
from geodesy.pairing import pair_epochs

DATA = Path(__file__).resolve().parent.parent / "data"
METHODS = ("gauss_newton", "gauss_helmert", "modified_gauss_helmert")
J_UNIT = 1e-8


def run(
    pair, method: str, *, conditioning: bool = True, max_iter: int = 100, tol: float = 0.0
) -> SimilarityResult:
    """Iterate from the identity; with tol=0 up to ``max_iter`` (the seed's table)."""
    src, tgt = pair.source, pair.target
    try:
        return estimate_similarity(
            src.xyz,
            tgt.xyz,
            src.cov,
            tgt.cov,
            method=method,
            initial="identity",
            conditioning=conditioning,
            tol=tol,
            max_iter=max_iter,
        )
    except ConvergenceError as err:
        return err.result


def main() -> None:
    pair = pair_epochs(
        read_station_csv(DATA / "istanbul_1997-10.csv"),
        read_station_csv(DATA / "istanbul_1998-03.csv"),
    )
    for conditioning in (False, True):
        state = "on" if conditioning else "off"
        print(f"J x 1e-6 per iteration from the identity, conditioning {state}")
        traces = {
            m: run(pair, m, conditioning=conditioning, max_iter=10).cost_trace for m in METHODS
        }
        print(f"{'it':>3} " + " ".join(f"{m:>22}" for m in METHODS))
        for k in range(max(len(t) for t in traces.values())):
            cells = [
                f"{J_UNIT * t[k] * 1e6:>22.16g}" if k < len(t) else " " * 22
                for t in traces.values()
            ]
            print(f"{k:>3} " + " ".join(cells))
        print()
    print("Iterations to convergence from the identity (default tol 1e-12, conditioning on):")
    for method in (*METHODS, "gauss_helmert_full"):
        r = run(pair, method, tol=1e-12)
        print(
            f"  {method:<24} {r.iterations} iterations, J = {J_UNIT * r.cost:.15e}, "
            f"t = {r.translation.round(4)}, s = {r.scale:.7f}, axis = {r.rotation_axis.round(9)}, "
            f"angle = {r.rotation_angle_deg:.9f} deg"
        )


if __name__ == "__main__":
    main()
