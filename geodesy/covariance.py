"""Validation and propagation of covariances (m^2): stacked 3x3 station blocks, and full
(3n, 3n) matrices in station order (x, y, z of station 0, then of station 1, ...).

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from geodesy import packed
from geodesy._typing import BoolArray, FloatArray
from geodesy.exceptions import CovarianceError, InputShapeError
from geodesy.limits import MAX_COORDINATE

SYMMETRY_RTOL = 1e-10
"""Allowed asymmetry ``|C - C^T|`` relative to the largest diagonal element."""
PSD_RTOL = 1e-12
"""Allowed negative eigenvalue relative to the largest one (rounding)."""
MAX_VARIANCE = MAX_COORDINATE**2
"""Largest accepted covariance element (input units squared)."""
SYMMETRY_TILE = 768
"""Rows and columns per tile of the symmetry check of a full matrix (cache-sized)."""


def station_label(index: int, ids: Sequence[str] | None) -> str:
    """``"station 3 ('BUDD')"`` or ``"station 3"``: how messages name a station."""
    if ids is None:
        return f"station {index}"
    return f"station {index} ({ids[index]!r})"


def validate_covariances(
    cov: ArrayLike, n: int, *, name: str, ids: Sequence[str] | None = None, context: str = ""
) -> FloatArray:
    """Check an ``(n, 3, 3)`` stack of covariance blocks and return it as float64.

    Each block must be finite, symmetric and positive semi-definite. A zero block
    is allowed (coordinates taken as error-free); whether the *combined*
    covariance of a station is regular is checked by the estimator.

    Parameters
    ----------
    cov : (n, 3, 3) array_like
        Covariance blocks, m^2.
    n : int
        Expected number of stations.
    name : str
        Argument name used in messages (``"source_cov"``).
    ids : sequence of str, optional
        Station ids, used in messages.
    context : str
        Prefix of messages (the caller's name).

    Returns
    -------
    (n, 3, 3) ndarray

    Raises
    ------
    InputShapeError
        Wrong shape, NaN or inf.
    CovarianceError
        An asymmetric or indefinite block; the message names the station.

    Examples
    --------
    >>> validate_covariances(np.eye(3)[None] * 1e-6, 1, name="cov").shape
    (1, 3, 3)
    """
    return _validated_blocks(cov, n, name=name, ids=ids, context=context)[0]


def _validated_blocks(
    cov: ArrayLike, n: int, *, name: str, ids: Sequence[str] | None, context: str
) -> tuple[FloatArray, FloatArray]:
    """:func:`validate_covariances` and the packed rows (6, n) of the blocks."""
    c = np.asarray(cov, dtype=float)
    if c.shape != (n, 3, 3):
        raise InputShapeError(
            f"{context}Expected `{name}` to have shape ({n}, 3, 3), got {c.shape}."
        )
    codes, rows = defects_and_rows(c)
    if codes.any():
        i = int(np.argmax(codes > 0))
        error = InputShapeError if codes[i] in (NOT_FINITE, TOO_LARGE) else CovarianceError
        raise error(f"{context}`{name}` of {station_label(i, ids)} {defect_text(c[i], codes[i])}.")
    return c, rows


_LOWER = np.array([3, 6, 7])
"""Flat indices (row-major) of ``yx, zx, zy`` in a 3x3 block."""
NOT_FINITE, TOO_LARGE, ASYMMETRIC, INDEFINITE = 1, 2, 3, 4
"""The codes of :func:`block_defects` (0: a valid covariance block)."""


def block_defects(c: FloatArray) -> NDArray[np.int8]:
    """Why each 3x3 block of ``c`` (..., 3, 3) is not a covariance: 0 (it is), or
    :data:`NOT_FINITE`, :data:`TOO_LARGE`, :data:`ASYMMETRIC`, :data:`INDEFINITE`.

    Positive semi-definiteness is checked on all seven principal minors of each
    block, relative to the block's scale (closed form on packed rows,
    :mod:`geodesy.packed`: a stacked eigen-decomposition costs ten times more).
    """
    return defects_and_rows(c)[0]


def defects_and_rows(c: FloatArray) -> tuple[NDArray[np.int8], FloatArray]:
    """:func:`block_defects` and the packed rows (6, ...) of ``c``'s upper triangles, which
    the check computes anyway (the estimators work on them)."""
    codes = np.zeros(c.shape[:-2], dtype=np.int8)
    flat = c.reshape(*c.shape[:-2], 9)
    upper = packed.pack(c)
    lower = packed.moveaxis(flat[..., _LOWER], -1, 0)  # yx, zx, zy
    # finite and within bounds, without temporaries: NaN fails both comparisons
    clean = upper.size == 0 or all(
        bool(part.max() <= MAX_VARIANCE) and bool(part.min() >= -MAX_VARIANCE)
        for part in (upper, lower)
    )
    rows = upper
    if not clean:  # the rare path: find the stations
        finite = np.isfinite(flat).all(axis=-1)
        codes[~finite] = NOT_FINITE
        with np.errstate(invalid="ignore"):
            codes[finite & (np.abs(flat) > MAX_VARIANCE).any(axis=-1)] = TOO_LARGE
        rows = np.where(codes == 0, upper, 0.0)
        lower = np.where(codes == 0, lower, 0.0)
    diagonal = packed.diagonal_scale(rows)
    gap = np.maximum(
        np.maximum(np.abs(rows[1] - lower[0]), np.abs(rows[2] - lower[1])),
        np.abs(rows[4] - lower[2]),
    )
    asymmetric = gap > SYMMETRY_RTOL * diagonal
    indefinite = ~packed.leading_minors_ok(rows, PSD_RTOL)
    if asymmetric.any() or indefinite.any():  # the rare path: code each station
        codes[(codes == 0) & asymmetric] = ASYMMETRIC
        codes[(codes == 0) & indefinite] = INDEFINITE
    return codes, upper


def defect_text(block: FloatArray, code: int) -> str:
    """What :func:`block_defects`' ``code`` says of ``block``, for a message."""
    if code == NOT_FINITE:
        return "holds NaN or inf"
    if code == TOO_LARGE:
        return f"exceeds {MAX_VARIANCE:g} in magnitude"
    if code == ASYMMETRIC:
        gap = float(np.abs(block - block.T).max())
        return f"is not symmetric (max |C - C^T| = {gap:.3g} m^2)"
    smallest = float(np.linalg.eigvalsh(0.5 * (block + block.T))[0])
    return f"is not positive semi-definite (smallest eigenvalue {smallest:.3g} m^2)"


def inverse_spd(
    cov: FloatArray, *, ids: Sequence[str] | None = None, context: str = ""
) -> FloatArray:
    """Invert a stack of symmetric positive-definite 3x3 blocks.

    Closed form (adjugate over determinant), ten times faster than a batched
    LAPACK call for 3x3 blocks; positive definiteness is checked on the leading
    principal minors (Sylvester's criterion), which the formula computes anyway.

    Parameters
    ----------
    cov : (n, 3, 3) ndarray
        Combined covariances ``S V S^T + V'`` (any consistent unit).

    Returns
    -------
    (n, 3, 3) ndarray
        The weight matrices (inverse unit).

    Raises
    ------
    CovarianceError
        A block is not positive definite (e.g. both epochs have a zero
        covariance for that station); the message names the station.

    Examples
    --------
    >>> inverse_spd(np.diag([4.0, 2.0, 1.0])[None])[0]
    array([[0.25, 0.  , 0.  ],
           [0.  , 0.5 , 0.  ],
           [0.  , 0.  , 1.  ]])
    """
    return packed.unpack(inverse_spd_rows(packed.pack(cov), ids=ids, context=context))


def inverse_spd_rows(
    rows: FloatArray, *, ids: Sequence[str] | None = None, context: str = ""
) -> FloatArray:
    """:func:`inverse_spd` of packed blocks (6, n) (:mod:`geodesy.packed`), packed."""
    inv, bad = packed.inverse(rows)
    if bad.any():
        i = int(np.argmax(bad))
        raise CovarianceError(
            f"{context}the combined covariance S V S^T + V' of {station_label(i, ids)} is not "
            "positive definite: at least one epoch must give it a regular covariance."
        )
    return inv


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


def cholesky_failure(err: np.linalg.LinAlgError, ids: Sequence[str] | None) -> str:
    """Where a Cholesky factorisation of a (3n, 3n) matrix stopped: row and station."""
    digits = "".join(c if c.isdigit() else " " for c in str(err)).split()
    if not digits:
        return str(err)
    row = int(digits[0]) - 1  # LAPACK names the leading minor of order row + 1
    return f"the leading minor ends at row {row} of 3n, {station_label(row // 3, ids)}"


def validate_full_covariance(
    cov: ArrayLike,
    n: int,
    *,
    name: str,
    ids: Sequence[str] | None = None,
    context: str = "",
    symmetric: bool = True,
) -> FloatArray:
    """Check a (3n, 3n) covariance in station order and return it as float64.

    Finite, within :data:`MAX_VARIANCE`, every 3x3 diagonal block as
    :func:`validate_covariances` requires, symmetric, and positive definite (a
    Cholesky factorisation; an all-zero matrix, error-free coordinates, is allowed).
    With ``symmetric=False`` (a cross covariance between two epochs) only the shape,
    the finiteness and the magnitude are checked.

    Raises
    ------
    InputShapeError
        Wrong shape, NaN or inf (naming the station of the first bad row).
    CovarianceError
        An asymmetric or indefinite matrix or block, naming the station.

    Examples
    --------
    >>> validate_full_covariance(np.eye(6) * 1e-6, 2, name="cov").shape
    (6, 6)
    """
    c = np.asarray(cov, dtype=float)
    if c.shape != (3 * n, 3 * n):
        raise InputShapeError(
            f"{context}Expected `{name}` to have shape ({3 * n}, {3 * n}) for {n} stations, "
            f"got {c.shape}."
        )
    for bad, what in (
        (~np.isfinite(c).all(axis=1), "holds NaN or inf"),
        ((np.abs(c) > MAX_VARIANCE).any(axis=1), f"exceeds {MAX_VARIANCE:g} in magnitude"),
    ):
        if bad.any():
            row = int(np.argmax(bad))
            raise InputShapeError(
                f"{context}`{name}` row {row} ({station_label(row // 3, ids)}) {what}."
            )
    if not symmetric:
        return c
    validate_covariances(blocks_of(c), n, name=name, ids=ids, context=context)
    scale = float(np.abs(np.diagonal(c)).max()) if n else 0.0
    for i in range(0, 3 * n, SYMMETRY_TILE):  # tiles: a transposed pass over 3n^2 is slow
        for j in range(i, 3 * n, SYMMETRY_TILE):
            gap = np.abs(
                c[i : i + SYMMETRY_TILE, j : j + SYMMETRY_TILE]
                - c[j : j + SYMMETRY_TILE, i : i + SYMMETRY_TILE].T
            )
            if gap.max(initial=0.0) > SYMMETRY_RTOL * scale:
                row = i + int(np.argmax(gap.max(axis=1)))
                raise CovarianceError(
                    f"{context}`{name}` is not symmetric in row {row} "
                    f"({station_label(row // 3, ids)}): max |C - C^T| = {gap.max():.3g} m^2."
                )
    if scale > 0:
        try:
            scipy.linalg.cholesky(c, lower=True, check_finite=False)
        except np.linalg.LinAlgError as err:
            raise CovarianceError(
                f"{context}`{name}` is not positive definite: {cholesky_failure(err, ids)}."
            ) from None
    return c


@dataclass(frozen=True)
class EpochCovariances:
    """The covariances of two epochs of n stations, as a fit uses them (m^2).

    Attributes
    ----------
    source, target : (n, 3, 3) ndarray
        Per-station blocks (of the full matrices when those are given).
    source_full, target_full : (3n, 3n) ndarray or None
        Full covariances in station order, when the fit uses correlations (both or
        neither: a blocks-only epoch is expanded to its block-diagonal matrix).
    cross : (3n, 3n) ndarray or None
        ``Cov(source noise, target noise)``, when given and used.
    """

    source: FloatArray
    target: FloatArray
    source_full: FloatArray | None = None
    target_full: FloatArray | None = None
    cross: FloatArray | None = None
    rows: tuple[FloatArray, FloatArray] | None = field(default=None, compare=False, repr=False)
    """The packed rows (6, n) of ``source`` and ``target`` when validation made them."""

    def packed_rows(self) -> tuple[FloatArray, FloatArray]:
        """``source`` and ``target`` as packed rows (6, n) (:mod:`geodesy.packed`), m^2."""
        if self.rows is not None:
            return self.rows
        return packed.pack(self.source), packed.pack(self.target)

    @property
    def full(self) -> bool:
        """Whether correlations between stations (or epochs) are used."""
        return self.source_full is not None

    def subset(self, mask: BoolArray) -> EpochCovariances:
        """The covariances of the stations in ``mask`` (sub-matrices: a subset of a
        Gaussian vector has the sub-covariance)."""
        rows = (3 * np.flatnonzero(mask)[:, None] + np.arange(3)).ravel()
        pick = None if not self.full else np.ix_(rows, rows)
        return EpochCovariances(
            self.source[mask],
            self.target[mask],
            None if self.source_full is None else self.source_full[pick],
            None if self.target_full is None else self.target_full[pick],
            None if self.cross is None else self.cross[pick],
        )

    def inflated(self, weights: FloatArray) -> EpochCovariances:
        """Covariances of station a divided by ``weights[a]`` (n,), correlations kept
        (``C_ab / sqrt(w_a w_b)``): the robust down-weighting of a station."""
        root = np.repeat(1.0 / np.sqrt(weights), 3)
        outer = np.outer(root, root)
        return EpochCovariances(
            self.source / weights[:, None, None],
            self.target / weights[:, None, None],
            None if self.source_full is None else self.source_full * outer,
            None if self.target_full is None else self.target_full * outer,
            None if self.cross is None else self.cross * outer,
        )


def per_station(M: FloatArray, x: FloatArray) -> FloatArray:
    """``(I_n (x) M) x``: the (3, 3) ``M`` applied to each station's rows of ``x`` (n, 3)
    or (n, 3, k)."""
    return np.einsum("ij,nj...->ni...", M, x)


@dataclass(frozen=True)
class CombinedCovariance:
    """``V(S) = S~ Sigma S~^T + Sigma' - S~ C - C^T S~^T``, ``S~ = I_n (x) S``: the
    covariance of the residuals ``e = r' - S r - t`` of two epochs with full covariances
    ``Sigma``, ``Sigma'`` and cross covariance ``C`` (the full form of seed 001 eq. 12), as
    an operator on the matrices of ``epochs`` (never copied or scaled).

    Attributes
    ----------
    epochs : EpochCovariances
        With ``source_full`` and ``target_full`` (m^2); ``cross`` None when the epochs
        are independent.
    scale : float
        Factor of every product: ``1 / L^2`` of the conditioning gives conditioned units,
        1 gives m^2.
    ids : sequence of str, optional
        Station ids, to name the station where ``V`` is not positive definite.
    """

    epochs: EpochCovariances
    scale: float = 1.0
    ids: Sequence[str] | None = None

    def __post_init__(self) -> None:
        if self.epochs.source_full is None or self.epochs.target_full is None:
            raise InputShapeError("CombinedCovariance: both epochs need full covariances.")

    @property
    def source(self) -> FloatArray:
        """``Sigma`` (3n, 3n), m^2."""
        assert self.epochs.source_full is not None  # __post_init__
        return self.epochs.source_full

    @property
    def target(self) -> FloatArray:
        """``Sigma'`` (3n, 3n), m^2."""
        assert self.epochs.target_full is not None  # __post_init__
        return self.epochs.target_full

    @property
    def cross(self) -> FloatArray | None:
        """``C = Cov(source noise, target noise)`` (3n, 3n), m^2, or None."""
        return self.epochs.cross

    @property
    def n(self) -> int:
        return self.source.shape[0] // 3

    def blocks(self, S: FloatArray) -> FloatArray:
        """The (n, 3, 3) diagonal blocks of ``V(S)``."""
        b = S @ blocks_of(self.source) @ S.T + blocks_of(self.target)
        if self.cross is not None:
            SC = S @ blocks_of(self.cross)
            b = b - SC - SC.swapaxes(1, 2)
        return self.scale * b

    def matvec(self, S: FloatArray, x: FloatArray) -> FloatArray:
        """``V(S) x`` for ``x`` (3n, k) (two or four BLAS products)."""
        n, k = self.n, x.shape[1]
        y = per_station(S.T, x.reshape(n, 3, k)).reshape(3 * n, k)  # S~^T x
        out = per_station(S, (self.source @ y).reshape(n, 3, k)).reshape(3 * n, k)
        out += self.target @ x
        if self.cross is not None:
            out -= per_station(S, (self.cross @ x).reshape(n, 3, k)).reshape(3 * n, k)
            out -= self.cross.T @ y
        return self.scale * out

    def dense(self, S: FloatArray) -> FloatArray:
        """``V(S)`` formed (3n, 3n)."""
        n = self.n
        left = per_station(S, self.source.reshape(n, 3, 3 * n))  # S~ Sigma
        V = (left.reshape(-1, 3) @ S.T).reshape(3 * n, 3 * n)  # ... S~^T
        V += self.target
        if self.cross is not None:
            SC = per_station(S, self.cross.reshape(n, 3, 3 * n)).reshape(3 * n, 3 * n)
            V -= SC
            V -= SC.T
        V *= self.scale
        return V

    def factor(self, S: FloatArray) -> FloatArray:
        """The lower Cholesky factor (3n, 3n) of ``V(S)``.

        Raises
        ------
        CovarianceError
            ``V(S)`` is not positive definite; the message names the station.
        """
        try:
            return scipy.linalg.cholesky(
                self.dense(S), lower=True, overwrite_a=True, check_finite=False
            )
        except np.linalg.LinAlgError as err:
            raise CovarianceError(
                "estimate_similarity: the combined covariance "
                "S Sigma S^T + Sigma' - S C - C^T S^T is not positive definite: "
                f"{cholesky_failure(err, self.ids)}."
            ) from None


def epoch_covariances(
    source_cov: ArrayLike,
    target_cov: ArrayLike,
    cross_cov: ArrayLike | None,
    n: int,
    *,
    mode: str,
    ids: Sequence[str] | None = None,
    context: str = "",
) -> EpochCovariances:
    """Validate the covariances of two epochs: (n, 3, 3) blocks or (3n, 3n) full each,
    and an optional (3n, 3n) cross covariance.

    ``mode="blocks"`` keeps the diagonal blocks only (every correlation between
    stations and epochs dropped); ``"full"`` keeps the full matrices when any is given.
    """
    blocks: list[FloatArray] = []
    rows: list[FloatArray] = []
    fulls: list[FloatArray | None] = []
    for name, given in (("source_cov", source_cov), ("target_cov", target_cov)):
        arr = np.asarray(given, dtype=float)
        if arr.ndim == 2:
            f = validate_full_covariance(arr, n, name=name, ids=ids, context=context)
            blocks.append(blocks_of(f))
            rows.append(packed.pack(blocks[-1]))
            fulls.append(f)
        else:
            b, r = _validated_blocks(arr, n, name=name, ids=ids, context=context)
            blocks.append(b)
            rows.append(r)
            fulls.append(None)
    cross = None
    if cross_cov is not None:
        cross = validate_full_covariance(
            cross_cov, n, name="cross_cov", ids=ids, context=context, symmetric=False
        )
    if mode == "blocks" or (cross is None and all(f is None for f in fulls)):
        return EpochCovariances(blocks[0], blocks[1], rows=(rows[0], rows[1]))
    source, target = (
        block_diagonal(b) if f is None else f for b, f in zip(blocks, fulls, strict=True)
    )
    return EpochCovariances(blocks[0], blocks[1], source, target, cross, rows=(rows[0], rows[1]))
