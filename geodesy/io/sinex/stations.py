"""The stations of a solution at an epoch: the segment valid then, positions propagated
with their velocities and the covariance of both."""

from __future__ import annotations

import numpy as np

from geodesy.covariance import blocks_of
from geodesy.epochs import EpochLike, parse_epoch
from geodesy.exceptions import StationFileError
from geodesy.io._common import checked_covariances, file_error
from geodesy.io.sinex.layout import POSITION, VELOCITY
from geodesy.io.sinex.read import Estimate, SinexSolution
from geodesy.stations import StationSet


def sinex_stations(
    solution: SinexSolution, *, epoch: EpochLike | None = None, frame: str | None = None
) -> StationSet:
    """The station coordinates of a SINEX solution as a :class:`StationSet`.

    Parameters
    ----------
    solution : SinexSolution
    epoch : float or str, optional
        Epoch of interest (decimal year or ISO date). Chooses, for a site with
        several solution numbers, the segment whose SOLUTION/EPOCHS interval
        contains it, and, when the file carries velocities, propagates positions
        and covariance to it. Default: the middle of the file's data span,
        without propagation.
    frame : str, optional
        Frame to assume when the file names none; must agree with a frame the
        file names.

    Raises
    ------
    StationFileError
        A site with only some of X/Y/Z, no segment valid at the epoch, zero or
        indefinite covariance blocks.

    See Also
    --------
    geodesy.io.read_sinex
        The solution read.
    geodesy.read_stations
        A station file of any format.
    """
    path = solution.path
    est = solution.estimates
    header = solution.header
    target = parse_epoch(epoch) if epoch is not None else None
    choose_at = target
    if choose_at is None and header["start"] is not None and header["end"] is not None:
        choose_at = 0.5 * (header["start"] + header["end"])
    notes = list(solution.warnings)

    by_site: dict[tuple[str, str, str], dict[str, Estimate]] = {}
    for e in est:
        if e.type in POSITION + VELOCITY:
            by_site.setdefault((e.code, e.pt, e.soln), {})[e.type] = e
    sites: dict[tuple[str, str], list[str]] = {}
    for (code, pt, soln), params in by_site.items():
        missing = [t for t in POSITION if t not in params]
        if missing:
            first = next(iter(params.values()))
            raise file_error(
                path,
                f"site {code} {pt} SOLN {soln} has {sorted(params)} but not {missing}.",
                line=first.line,
                block="SOLUTION/ESTIMATE",
            )
        has_vel = [t for t in VELOCITY if t in params]
        if has_vel and len(has_vel) != 3:
            raise file_error(
                path,
                f"site {code} {pt} SOLN {soln} has only {has_vel} of the velocities.",
                line=params[has_vel[0]].line,
                block="SOLUTION/ESTIMATE",
            )
        sites.setdefault((code, pt), []).append(soln)

    chosen: list[tuple[str, str, str]] = []
    for (code, pt), solns in sites.items():
        if len(solns) == 1:
            chosen.append((code, pt, solns[0]))
            continue
        valid = [s for s in solns if _valid_at(solution.epochs.get((code, pt, s)), choose_at)]
        if len(valid) != 1:
            raise file_error(
                path,
                f"site {code} {pt} has solutions {solns}; "
                f"{len(valid)} of them are valid at epoch {choose_at} (from "
                "SOLUTION/EPOCHS): give an epoch inside one segment.",
                block="SOLUTION/EPOCHS",
            )
        chosen.append((code, pt, valid[0]))
        notes.append(
            f"{code} {pt}: solution number {valid[0]} taken (valid at {choose_at:.4f}; "
            f"segments {solns})."
        )

    codes = [c for c, _, _ in chosen]
    ids = tuple(c if codes.count(c) == 1 else f"{c}:{pt}" for c, pt, _ in chosen)
    pos_index = np.array([[by_site[k][t].index - 1 for t in POSITION] for k in chosen])
    values = np.array([e.value for e in est])
    xyz = values[pos_index]
    ref_epochs = np.array(
        [
            np.nan if by_site[k]["STAX"].ref_epoch is None else by_site[k]["STAX"].ref_epoch
            for k in chosen
        ]
    )
    n = len(chosen)
    if solution.covariance is None:
        sd = np.array([e.std_dev for e in est])[pos_index]
        full = None
        cov = sd[:, :, None] ** 2 * np.eye(3)
        notes.append("no MATRIX_ESTIMATE block: covariance from STD_DEV only (no correlations).")
    else:
        rows = pos_index.ravel()
        full = solution.covariance[np.ix_(rows, rows)]
        all_velocities = all("VELX" in by_site[k] for k in chosen)
        epochs_out = ref_epochs
        if target is not None and all_velocities:
            vel_index = np.array([[by_site[k][t].index - 1 for t in VELOCITY] for k in chosen])
            dt = np.repeat(target - ref_epochs, 3)
            vrows = vel_index.ravel()
            C = solution.covariance
            Cxv = C[np.ix_(rows, vrows)]
            Cvv = C[np.ix_(vrows, vrows)]
            # x(t) = x0 + v (t - t0): C(t) = Cxx + Cxv D + D Cvx + D Cvv D, D = diag(t - t0)
            full = full + Cxv * dt[None, :] + dt[:, None] * Cxv.T + dt[:, None] * Cvv * dt[None, :]
            xyz = xyz + values[vel_index] * (target - ref_epochs)[:, None]
            epochs_out = np.full(n, target)
            notes.append(
                f"positions and covariance propagated with the velocities to {target:.4f}."
            )
        ref_epochs = epochs_out
        cov = blocks_of(full)
    cov = checked_covariances(cov, ids, path)
    return StationSet(
        ids=ids,
        xyz=xyz,
        cov=cov,
        epochs=ref_epochs,
        full_cov=full,
        frame=_agree_frame(solution.frame, frame, path),
        source=path,
        notes=tuple(notes),
        metadata={
            "format": "sinex",
            "version": solution.version,
            "header": solution.header,
            "statistics": solution.statistics,
            "matrix": solution.matrix_form,
            "solution_numbers": {i: s for i, (_, _, s) in zip(ids, chosen, strict=True)},
            "domes": {
                i: solution.sites.get((c, p), {}).get("domes", "")
                for i, (c, p, _) in zip(ids, chosen, strict=True)
            },
        },
    )


def _valid_at(
    span: tuple[float | None, float | None, float | None] | None, epoch: float | None
) -> bool:
    if span is None or epoch is None:
        return False
    start, end, _ = span
    return (start is None or start <= epoch) and (end is None or epoch <= end)


def _agree_frame(in_file: str | None, given: str | None, path: str) -> str | None:
    if in_file and given:
        from geodesy.frames import normalize_frame

        if normalize_frame(in_file) != normalize_frame(given):
            raise StationFileError(
                f"{path}: the file is in {in_file}, but frame={given!r} was given."
            )
    return in_file or given
