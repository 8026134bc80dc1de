"""Writing station coordinates and their covariance as a SINEX 2.02 file."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from geodesy.exceptions import StationIdError
from geodesy.io.sinex.layout import POSITION, format_sinex_epoch
from geodesy.stations import StationSet


def write_sinex(
    stations: StationSet, path: str | Path, *, agency: str = "GDY", comments: Iterable[str] = ()
) -> None:
    """Write station coordinates with their covariance as a SINEX 2.02 file.

    Values are written with 15 significant digits (Fortran E21.14), the covariance as
    ``MATRIX_ESTIMATE L COVA`` (the full matrix when the set has one, else its
    3x3 blocks), epochs as YY:DDD:SSSSS (1-second resolution).

    See Also
    --------
    geodesy.io.read_sinex
        The inverse.
    """
    n = len(stations)
    codes = [s.split(":")[0] for s in stations.ids]
    if any(len(c) > 4 for c in codes) or len(set(codes)) != n:
        raise StationIdError(
            "write_sinex: SINEX site codes are at most 4 characters and unique; "
            f"got {list(stations.ids)[:5]}..."
        )
    epochs = stations.epochs
    known = epochs[np.isfinite(epochs)]
    start = format_sinex_epoch(float(known.min()) if known.size else None)
    end = format_sinex_epoch(float(known.max()) if known.size else None)
    created = start
    out = [f"%=SNX 2.02 {agency:<3} {created} {agency:<3} {start} {end} P {3 * n:05d} 2 S"]
    out += [f"* {c}" for c in comments]
    if stations.frame:
        out += ["+FILE/REFERENCE", f" {'REFERENCE FRAME':<18} {stations.frame}", "-FILE/REFERENCE"]
    out += ["+SITE/ID", "*CODE PT __DOMES__ T _STATION DESCRIPTION__"]
    for code in codes:
        out.append(f" {code:<4}  A {'':9} P {code:<22}")
    out += [
        "-SITE/ID",
        "+SOLUTION/EPOCHS",
        "*CODE PT SOLN T _DATA_START_ __DATA_END__ _MEAN_EPOCH_",
    ]
    for code, t in zip(codes, epochs, strict=True):
        e = format_sinex_epoch(float(t))
        out.append(f" {code:<4}  A    1 P {e} {e} {e}")
    out += [
        "-SOLUTION/EPOCHS",
        "+SOLUTION/ESTIMATE",
        "*INDEX TYPE__ CODE PT SOLN _REF_EPOCH__ UNIT S __ESTIMATED VALUE____ _STD_DEV___",
    ]
    full = stations.full_cov
    if full is None:
        full = np.zeros((3 * n, 3 * n))
        for a in range(n):
            full[3 * a : 3 * a + 3, 3 * a : 3 * a + 3] = stations.cov[a]
    sd = np.sqrt(np.diag(full))
    for a, code in enumerate(codes):
        e = format_sinex_epoch(float(epochs[a]))
        for k, t in enumerate(POSITION):
            i = 3 * a + k
            out.append(
                f" {i + 1:5d} {t:<6} {code:<4}  A    1 {e} m    2 "
                f"{stations.xyz[a, k]:21.14E} {sd[i]:11.5E}"
            )
    out += [
        "-SOLUTION/ESTIMATE",
        "+SOLUTION/MATRIX_ESTIMATE L COVA",
        "*PARA1 PARA2 ____PARA2+0__________ ____PARA2+1__________ ____PARA2+2__________",
    ]
    for row in range(3 * n):
        for col in range(0, row + 1, 3):
            cells = [full[row, c] for c in range(col, min(col + 3, row + 1))]
            if any(cells):
                out.append(f" {row + 1:5d} {col + 1:5d} " + " ".join(f"{v:21.14E}" for v in cells))
    out += ["-SOLUTION/MATRIX_ESTIMATE L COVA", "%ENDSNX"]
    Path(path).write_text("\n".join(out) + "\n")
