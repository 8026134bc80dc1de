"""What the services refuse, as domain exceptions: no HTTP here.

A service raises one of these; the edge turns it into what its user sees, each in one
place: :func:`app.errors.problem_of` (the HTTP status and the RFC 9457 problem document,
also stored on a failed job) and :func:`app.cli.exit_code` (the command line's exit
code). Each class's ``title`` names the kind of refusal for a person; it is also the
problem document's ``title`` and the last part of its ``type``.
"""

from __future__ import annotations

from typing import Any

from geodesy.exceptions import ConvergenceError, GeodesyError, TimeBudgetError


class ServiceError(Exception):
    """Base class: a request the service cannot carry out, and why.

    Parameters
    ----------
    detail : str
        What is wrong, for a person: names the station, file, line or field.
    **extra
        Members the problem document carries as well (``field``, ``station``, ``error``,
        ``option``).
    """

    title: str = "Invalid data"

    def __init__(self, detail: str, **extra: Any) -> None:
        super().__init__(detail)
        self.detail, self.extra = detail, extra


class NotFoundError(ServiceError):
    """No network, dataset, job, result or station of that id or name."""

    title = "Not found"


class ConflictError(ServiceError):
    """The request contradicts what is stored: a name taken, an epoch already there, a
    concurrent change."""

    title = "Conflict"


class BusyError(ServiceError):
    """The stored data kept changing under the request; retrying later succeeds."""

    title = "Busy"


class QueueFullError(ServiceError):
    """As many jobs are queued or running as the service takes."""

    title = "Too many requests"


class InvalidRequestError(ServiceError):
    """A form field, query or flag is missing or outside its choices."""

    title = "Invalid request"


class InvalidDataError(ServiceError):
    """The data sent cannot be used: duplicate ids, NaN, bad covariances, no epoch."""

    title = "Invalid data"


class InvalidFileError(ServiceError):
    """A file named on the command line or in a form cannot be read."""

    title = "Invalid file"


class InvalidWebhookError(ServiceError):
    """A webhook address the service will not call."""

    title = "Invalid webhook"


class InvalidReferenceError(ServiceError):
    """A network's reference (dataset, model, epoch) does not fit together."""

    title = "Invalid reference"


class NotGeocentricError(ServiceError):
    """Geodetic output (ENU axes, GeoJSON) of stations that are not in an ECEF frame."""

    title = "Not geocentric"


class TooManyStationsError(ServiceError):
    """More stations than ``GEODESY_MAX_STATIONS`` allows."""

    title = "Too many stations"


class JobInterruptedError(ServiceError):
    """A job whose server or worker stopped while it ran, and that is not run again."""

    title = "Interrupted"


class InternalError(ServiceError):
    """A job that raised what no service expects (the log has the traceback)."""

    title = "Internal error"


_LIBRARY_TITLES = {
    ConvergenceError.__name__: "Did not converge",
    TimeBudgetError.__name__: "Over the time budget",
}


class LibraryError(ServiceError):
    """An error of :mod:`geodesy` (its message names station, file and line), by the name
    of its class: ``error`` in the problem document, and the title that says what kind
    it is (``"Did not converge"``, ``"Over the time budget"``, otherwise
    ``"Invalid data"``)."""

    def __init__(self, error_type: str, detail: str, **extra: Any) -> None:
        super().__init__(detail, error=error_type, **extra)
        self.error_type = error_type
        self.title = _LIBRARY_TITLES.get(error_type, "Invalid data")

    @classmethod
    def of(cls, err: GeodesyError, detail: str | None = None) -> LibraryError:
        """``err`` (its message, or ``detail`` where the service rewrites it, e.g. to the
        uploaded file names), with ``option`` when an option resolves it."""
        extra = {} if err.option is None else {"option": err.option}
        return cls(type(err).__name__, str(err) if detail is None else detail, **extra)
