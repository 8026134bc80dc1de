"""Build small SINEX texts for the tests, independently of geodesy.io.write_sinex."""

from __future__ import annotations

import numpy as np


def sinex_text(
    codes: list[str],
    xyz: np.ndarray,
    cov: np.ndarray,
    *,
    storage: str = "L",
    kind: str = "COVA",
    epoch: str = "24:001:43200",
    velocities: np.ndarray | None = None,
    solns: list[str] | None = None,
    segments: list[tuple[str, str]] | None = None,
    frame: str | None = None,
    statistics: dict[str, str] | None = None,
    apriori: tuple[np.ndarray, np.ndarray] | None = None,
) -> str:
    """A SINEX 2.02 text; ``cov`` covers all parameters in ESTIMATE order (positions, then
    the velocities of each site right after its position when ``velocities`` is given).

    ``apriori`` = (values (p,), covariance of the constraints (p, p), zero where a
    parameter is free) adds SOLUTION/APRIORI and SOLUTION/MATRIX_APRIORI L COVA and
    gives the constrained parameters constraint code 0."""
    solns = solns or ["1"] * len(codes)
    segments = segments or [("24:001:00000", "24:001:86370")] * len(codes)
    types = ["STAX", "STAY", "STAZ"] + (["VELX", "VELY", "VELZ"] if velocities is not None else [])
    rows = []
    for a, code in enumerate(codes):
        for k, t in enumerate(types):
            value = xyz[a, k] if k < 3 else velocities[a, k - 3]
            unit = "m   " if k < 3 else "m/y "
            rows.append((t, code, solns[a], unit, value))
    p = len(rows)
    sd = np.sqrt(np.diag(cov))
    out = [f"%=SNX 2.02 TST {epoch} TST 24:001:00000 24:001:86370 P {p:05d} 2 S"]
    if frame:
        out += ["+FILE/REFERENCE", f" REFERENCE FRAME    {frame}", "-FILE/REFERENCE"]
    if statistics:
        out += ["+SOLUTION/STATISTICS"]
        out += [f" {k:<30} {v:>22}" for k, v in statistics.items()]
        out += ["-SOLUTION/STATISTICS"]
    out += ["+SOLUTION/EPOCHS"]
    seen = set()
    for a, code in enumerate(codes):
        if (code, solns[a]) in seen:
            continue
        seen.add((code, solns[a]))
        s, e = segments[a]
        out.append(f" {code:<4}  A {solns[a]:>4} P {s} {e} {s}")
    codes_s = ["2"] * p
    if apriori is not None:
        codes_s = ["0" if apriori[1][i, i] > 0 else "2" for i in range(p)]
    out += ["-SOLUTION/EPOCHS", "+SOLUTION/ESTIMATE"]
    for i, (t, code, soln, unit, value) in enumerate(rows, start=1):
        out.append(
            f" {i:5d} {t:<6} {code:<4}  A {soln:>4} {epoch} {unit} {codes_s[i - 1]} "
            f"{value:21.14E} {sd[i - 1]:11.5E}"
        )
    out += ["-SOLUTION/ESTIMATE"]
    if apriori is not None:
        values, constraint = apriori
        out += ["+SOLUTION/APRIORI"]
        for i, (t, code, soln, unit, _) in enumerate(rows, start=1):
            out.append(
                f" {i:5d} {t:<6} {code:<4}  A {soln:>4} {epoch} {unit} {codes_s[i - 1]} "
                f"{values[i - 1]:21.14E} {np.sqrt(constraint[i - 1, i - 1]):11.5E}"
            )
        out += ["-SOLUTION/APRIORI", "+SOLUTION/MATRIX_APRIORI L COVA"]
        for r in range(p):
            for c0 in range(0, r + 1, 3):
                cells = constraint[r, c0 : min(c0 + 3, r + 1)]
                if np.any(cells):
                    out.append(f" {r + 1:5d} {c0 + 1:5d} " + " ".join(f"{v:21.14E}" for v in cells))
        out += ["-SOLUTION/MATRIX_APRIORI L COVA"]
    if kind == "CORR":
        M = cov / np.outer(sd, sd)
        np.fill_diagonal(M, sd)
    elif kind == "INFO":
        M = np.linalg.inv(cov)
    else:
        M = cov
    out += [f"+SOLUTION/MATRIX_ESTIMATE {storage} {kind}"]
    for r in range(p):
        cols = range(0, r + 1) if storage == "L" else range(r, p)
        cols = list(cols)
        for start in range(0, len(cols), 3):
            chunk = cols[start : start + 3]
            out.append(
                f" {r + 1:5d} {chunk[0] + 1:5d} " + " ".join(f"{M[r, c]:21.14E}" for c in chunk)
            )
    out += [f"-SOLUTION/MATRIX_ESTIMATE {storage} {kind}", "%ENDSNX"]
    return "\n".join(out) + "\n"


def random_cov(rng: np.random.Generator, p: int, scale: float = 1e-6) -> np.ndarray:
    """A well-conditioned SPD matrix (p, p) with correlations between all parameters."""
    A = rng.normal(size=(p, p))
    return scale * (A @ A.T / p + np.eye(p))
