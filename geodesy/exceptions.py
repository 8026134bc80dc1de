"""Exception hierarchy.

Every error the library raises derives from :class:`GeodesyError` and from the
builtin exception a caller would expect (``ValueError`` for bad input,
``RuntimeError`` for a failed iteration), so ``except ValueError`` keeps working.
"""

from __future__ import annotations

from typing import Any


class GeodesyError(Exception):
    """Base class of all errors raised by :mod:`geodesy`.

    Attributes
    ----------
    option : str or None
        The option that resolves the error when one does (``"format"``, ``"frame"``):
        the message names it as an option, and each interface says how it is given
        (the command line as its flag, ``--format``).
    """

    def __init__(self, *args: object, option: str | None = None) -> None:
        super().__init__(*args)
        self.option = option


class InputShapeError(GeodesyError, ValueError):
    """An array has the wrong shape, or holds NaN/inf."""


class CovarianceError(GeodesyError, ValueError):
    """A covariance block is asymmetric, indefinite or singular where it must not be."""


class DegenerateGeometryError(GeodesyError, ValueError):
    """Too few stations, or collinear/coincident ones: the parameters are not determined."""


class StationFileError(GeodesyError, ValueError):
    """A station file is malformed; the message names the file, line and field."""


class ConvergenceError(GeodesyError, RuntimeError):
    """An iteration hit its cap without meeting the convergence test.

    Attributes
    ----------
    iterations : int
        Number of iterations carried out.
    last_step_norm : float
        Norm of the last parameter update (conditioned units, dimensionless).
    result : object or None
        The estimate after the last iteration (a
        :class:`geodesy.similarity.SimilarityResult` with ``converged=False``),
        kept so that a caller can still inspect ``cost_trace``; ``None`` when the
        iteration diverged (singular normal matrix or non-finite J).
    """

    def __init__(
        self, message: str, *, iterations: int, last_step_norm: float, result: Any = None
    ) -> None:
        super().__init__(message)
        self.iterations = iterations
        self.last_step_norm = last_step_norm
        self.result = result


class StationIdError(GeodesyError, ValueError):
    """Station ids that cannot be used where they go: duplicated, or not valid SINEX site
    codes (at most 4 characters, unique) for a file being written."""


class UnknownStationError(GeodesyError, KeyError):
    """No station of that id in a result (a ``KeyError``: the lookup of a mapping)."""


class CameraError(GeodesyError, ValueError):
    """A camera's parameters are not usable: a rotation that is not one, a focal length
    that is not positive, a centre that is not finite."""


class FrameError(GeodesyError, ValueError):
    """A reference frame is unknown, or a transformation between frames is not possible."""


class EpochError(GeodesyError, ValueError):
    """An epoch that is not a date or decimal year, not finite, or out of range."""


class OptionError(GeodesyError, ValueError):
    """An option is outside its choices or bounds; the message names the option."""


class SampleNotFoundError(GeodesyError, FileNotFoundError):
    """No packaged sample of that name (:func:`geodesy.samples.sample`)."""


class MissingDependencyError(GeodesyError, ImportError):
    """An optional dependency that the call needs is not installed; the message names the
    extra that brings it."""


class TimeBudgetError(GeodesyError, RuntimeError):
    """A computation ran past the wall-clock budget it was given (:mod:`geodesy.budget`)."""
