"""Which of the 7 parameters are estimated: full similarity, rigid motion, or translation only.

The iterations always work with the 7-vector ``theta = (dq, tau)``; a model is a
basis ``P`` (7, m) of the allowed updates, so that a step solves
``(P^T N P) phi = P^T b`` and moves ``theta`` by ``P phi`` (the subsets users of
Bernese HELMR1 and pytrf expect: 3, 6 or 7 parameters).

* ``"similarity"``: ``P = I`` (7 parameters).
* ``"rigid"``: rotation and translation, scale fixed at 1 (6). The quaternion is
  kept at unit length: updates lie in the tangent space spanned by
  ``q (x) (0, e_i)`` and ``q`` is renormalised after each step.
* ``"translation"``: translation only, ``S = I`` (3).
"""

from __future__ import annotations

import numpy as np

from geodesy import packed
from geodesy._typing import FloatArray

N_PARAMETERS = {"similarity": 7, "rigid": 6, "translation": 3}
FIXED_PARAMETERS = {"similarity": (), "rigid": (6,), "translation": (3, 4, 5, 6)}
"""Indices into PARAMETER_NAMES (tx, ty, tz, rx, ry, rz, scale) that a model holds fixed."""


def parameter_basis(model: str, q: FloatArray) -> FloatArray | None:
    """Basis ``P`` (..., 7, m) of the updates allowed by ``model`` at quaternion ``q``
    (..., 4); ``None`` = I (the similarity)."""
    if model == "similarity":
        return None
    q = np.asarray(q, dtype=float)
    if model == "translation":
        return np.broadcast_to(np.vstack([np.zeros((4, 3)), np.eye(3)]), (*q.shape[:-1], 7, 3))
    w, x, y, z = packed.moveaxis(q / np.linalg.norm(q, axis=-1, keepdims=True), -1, 0)
    # q (x) (0, e_i), i = 1..3: orthonormal, orthogonal to q (rotations about the axes)
    rows = ([-x, -y, -z], [w, -z, y], [z, w, -x], [-y, x, w])
    P = np.zeros((*q.shape[:-1], 7, 6))
    P[..., :4, :3] = np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)
    P[..., 4:, 3:] = np.eye(3)
    return P


def restrict(theta: FloatArray, model: str) -> FloatArray:
    """``theta`` (..., 7) put back on the model: unit quaternion (rigid) or ``dq = 0``
    (translation).

    The rigid renormalisation is done on the increment ``dq = (a, v)``: with
    ``|q| = sqrt((1 + a)^2 + |v|^2)``,
    ``q0/|q| - 1 = -|v|^2 / ((1 + a + |q|) |q|)`` for ``1 + a >= 0``, free of the
    cancellation of ``q0/|q| - 1``.
    """
    if model == "similarity":
        return theta
    out = np.array(theta, dtype=float)
    if model == "translation":
        out[..., :4] = 0.0
        return out
    a, v = out[..., 0], out[..., 1:4]
    v2 = np.sum(v * v, axis=-1)
    norm = np.sqrt((1.0 + a) ** 2 + v2)
    with np.errstate(divide="ignore", invalid="ignore"):
        out[..., 0] = np.where(
            1.0 + a >= 0, -v2 / ((1.0 + a + norm) * norm), (1.0 + a - norm) / norm
        )
    out[..., 1:4] = v / norm[..., None]
    return out
