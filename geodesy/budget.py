"""A wall-clock budget for one computation: ``with time_budget(20.0): ...``.

A server gives its synchronous requests a budget so that no request holds a core for
ever (issue 22). Python cannot stop a thread from outside, so the budget is
cooperative: the iterations of the estimators (single and batched), of the image
triangulation and of the stable-point searches call :func:`check_budget` once per
step, which raises :class:`~geodesy.exceptions.TimeBudgetError` once the budget is
spent. A computation therefore ends within one step (one iteration, one candidate
fit) of its budget.

The deadline is a context variable: every thread and every task has its own, a nested
budget can only shorten the one around it, and code run outside any budget never
stops.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

from geodesy.exceptions import OptionError, TimeBudgetError

_deadline: ContextVar[tuple[float, float]] = ContextVar(
    "geodesy_deadline", default=(math.inf, math.inf)
)
"""(monotonic deadline, budget in s) of the computation running in this context."""


@contextmanager
def time_budget(seconds: float) -> Iterator[None]:
    """Run the body within ``seconds`` of wall-clock time (float, s, > 0).

    Raises
    ------
    OptionError
        ``seconds`` not a positive number.
    TimeBudgetError
        From inside the body, at the first check after the budget ran out.
    """
    if not seconds > 0:
        raise OptionError(f"time budget: must be a positive number of seconds, got {seconds}")
    outer = _deadline.get()
    deadline = time.monotonic() + seconds
    token = _deadline.set((deadline, seconds) if deadline < outer[0] else outer)
    try:
        yield
    finally:
        _deadline.reset(token)


def check_budget() -> None:
    """Raise :class:`~geodesy.exceptions.TimeBudgetError` if this context's budget is spent.

    Costs a context-variable read and a clock read (about 0.1 us): called once per
    iteration of the loops that may run long.
    """
    deadline, seconds = _deadline.get()
    if time.monotonic() > deadline:
        raise TimeBudgetError(
            f"the computation ran past its time budget of {seconds:g} s and was stopped"
        )
