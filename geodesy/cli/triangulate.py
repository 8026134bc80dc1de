"""``geodesy triangulate``: 3-D points from two calibrated images (seed 000).

Seed 000: N. Yano, K. Kanatani, "Optimal planar scene triangulation", IPSJ SIG
Technical Report (CVIM)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from geodesy.cli.common import EXIT_OK, EXIT_USAGE
from geodesy.exceptions import StationFileError
from geodesy.stations import StationSet


def _cmd_triangulate(args: argparse.Namespace) -> int:
    import pandas as pd

    from geodesy.io import write_station_csv
    from geodesy.photogrammetry import Camera, triangulate_points

    try:
        table = pd.read_csv(args.correspondences)
        cams = json.loads(Path(args.cameras).read_text())
        cameras = [
            Camera(
                np.array(cams[k]["rotation"]),
                np.array(cams[k]["centre"]),
                float(cams[k]["focal_px"]),
            )
            for k in ("camera1", "camera2")
        ]
        p1 = table[["x1_px", "y1_px"]].to_numpy(dtype=float)
        p2 = table[["x2_px", "y2_px"]].to_numpy(dtype=float)
    except (KeyError, ValueError, TypeError, json.JSONDecodeError, pd.errors.ParserError) as err:
        raise StationFileError(f"{args.correspondences} / {args.cameras}: {err}") from None
    if args.plane_sigma is not None and not (args.plane or args.estimate_plane):
        print("geodesy: --plane-sigma needs --plane or --estimate-plane", file=sys.stderr)
        return EXIT_USAGE
    plane = None
    if args.plane:
        nx, ny, nz, d = (float(v) for v in args.plane.split(","))
        plane = (np.array([nx, ny, nz]), d)
    out = triangulate_points(
        p1,
        p2,
        *cameras,
        plane=plane,
        estimate_plane=args.estimate_plane,
        sigma_px=args.sigma_px,
        plane_sigma=args.plane_sigma,
    )
    t = out.triangulation
    ids = tuple(str(i) for i in table["id"])
    write_station_csv(
        StationSet(ids, t.points, t.points_covariance, np.full(len(ids), np.nan)), args.output
    )
    print(
        f"geodesy: {len(ids)} points ({out.mode}), RMS reprojection "
        f"{t.rms_reprojection_px:.4f} px, "
        f"written to {Path(args.output).resolve()}",
        file=sys.stderr,
    )
    return EXIT_OK
