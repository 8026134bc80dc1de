"""Write the synthetic stereo example of ``data/stereo/`` (a dam wall seen by two cameras).

Run: ``.venv/bin/python tools/make_stereo_example.py``. A 8 x 5 grid of targets on a
wall 21 m long and 8 m high (local frame, metres: x along the wall, y up, z from the
cameras towards the wall), photographed from 40 m by two fixed cameras 10 m apart
(f = 4000 px) at two epochs. Between the epochs the wall block turns by 20 arcsec
about the vertical, shifts by (4, -2, 6) mm and target W34 moves a further 40 mm
along the wall (a local deformation). Image noise sigma = 0.3 px, seeded.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from geodesy.photogrammetry.cameras import look_at

SEED = 20261212
SIGMA_PX = 0.3
OUT = Path(__file__).resolve().parent.parent / "data" / "stereo"


def main() -> None:
    rng = np.random.default_rng(SEED)
    gx, gy = np.meshgrid(np.linspace(-10.5, 10.5, 8), np.linspace(1.0, 9.0, 5))
    wall = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    ids = [f"W{r + 1}{c + 1}" for r in range(5) for c in range(8)]
    cam1 = look_at([-5.0, 5.0, -40.0], [0.0, 5.0, 0.0], 4000.0)
    cam2 = look_at([5.0, 5.0, -40.0], [0.0, 5.0, 0.0], 4000.0)
    turn = Rotation.from_rotvec(np.radians(20.0 / 3600.0) * np.array([0.0, 1.0, 0.0]))
    moved = turn.apply(wall) + np.array([0.004, -0.002, 0.006])
    moved[ids.index("W34")] += [0.040, 0.0, 0.0]
    OUT.mkdir(parents=True, exist_ok=True)
    cams = {
        name: {"rotation": c.rotation.tolist(), "centre": c.centre.tolist(), "focal_px": c.focal_px}
        for name, c in (("camera1", cam1), ("camera2", cam2))
    }
    (OUT / "cameras.json").write_text(json.dumps(cams, indent=1) + "\n")
    for epoch, X in ((1, wall), (2, moved)):
        p1 = cam1.project(X) + rng.normal(scale=SIGMA_PX, size=(len(X), 2))
        p2 = cam2.project(X) + rng.normal(scale=SIGMA_PX, size=(len(X), 2))
        table = pd.DataFrame(
            {
                "id": ids,
                "x1_px": p1[:, 0],
                "y1_px": p1[:, 1],
                "x2_px": p2[:, 0],
                "y2_px": p2[:, 1],
            }
        )
        table.to_csv(OUT / f"targets_epoch{epoch}.csv", index=False, float_format="%.3f")
    print(f"written: {sorted(p.name for p in OUT.iterdir())}")


if __name__ == "__main__":
    main()
