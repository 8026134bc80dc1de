"""Array operations on covariances: propagation, sigmas and correlations, the blocks of a
full matrix and back."""

from __future__ import annotations

import numpy as np

from geodesy._typing import FloatArray


def propagate(jacobian: FloatArray, cov: FloatArray) -> FloatArray:
    """First-order propagation ``J C J^T`` (batched over leading axes)."""
    J = np.asarray(jacobian)
    return J @ cov @ J.swapaxes(-1, -2)


def cov_from_sigma_corr(sigma: FloatArray, corr: FloatArray) -> FloatArray:
    """(n, 3, 3) covariance from sigmas (n, 3) and correlations (n, 3) ordered (r01, r02, r12).

    Examples
    --------
    >>> cov_from_sigma_corr(np.array([[1.0, 2.0, 3.0]]), np.array([[0.5, 0.0, 0.0]]))[0, 0, 1]
    np.float64(1.0)
    """
    n = sigma.shape[0]
    R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    R[:, 0, 1] = R[:, 1, 0] = corr[:, 0]
    R[:, 0, 2] = R[:, 2, 0] = corr[:, 1]
    R[:, 1, 2] = R[:, 2, 1] = corr[:, 2]
    return sigma[:, :, None] * R * sigma[:, None, :]


def blocks_of(full_cov: FloatArray) -> FloatArray:
    """The (n, 3, 3) diagonal blocks of a (3n, 3n) covariance."""
    n = full_cov.shape[0] // 3
    idx = np.arange(n)
    return full_cov.reshape(n, 3, n, 3)[idx, :, idx, :]


def block_diagonal(blocks: FloatArray) -> FloatArray:
    """The (3n, 3n) matrix with the (n, 3, 3) ``blocks`` on its diagonal."""
    n = blocks.shape[0]
    out = np.zeros((n, 3, n, 3))
    idx = np.arange(n)
    out[idx, :, idx, :] = blocks
    return out.reshape(3 * n, 3 * n)


def has_correlations(full_cov: FloatArray) -> bool:
    """Whether a (3n, 3n) covariance has any non-zero element off its 3x3 diagonal blocks
    (counted, not copied: the blocks are a subset of the elements)."""
    return int(np.count_nonzero(full_cov)) > int(np.count_nonzero(blocks_of(full_cov)))


def per_station(M: FloatArray, x: FloatArray) -> FloatArray:
    """``(I_n (x) M) x``: the (3, 3) ``M`` applied to each station's rows of ``x`` (n, 3)
    or (n, 3, k)."""
    return np.einsum("ij,nj...->ni...", M, x)
