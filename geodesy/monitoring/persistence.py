"""States that hold: a station changes level only when k of its last m epochs say so.

One epoch's raw state (:func:`geodesy.monitoring.station_states`) is a test at level
``alpha``: on a network of stable stations it is over a level now and then by chance,
and a station whose reference is one noisy day sits at the edge and flaps. A
:class:`Persistence` of ``k`` of ``m`` holds the levels (hysteresis):

* the station *enters* a higher level when at least ``k`` of its last ``m`` epochs
  reach it (the highest such level);
* it *returns* to a lower level only when fewer than ``k`` of the last ``m`` reach the
  level it is at (to the highest level that ``k`` of them still reach, ``"ok"`` at
  the least).

``k = m = 1`` is the raw state itself. The window holds the station's last ``m``
epochs *with a level*: an epoch without data, in training or without a model is
shown as such and leaves the held level and the window as they were.

False alarms (independent epochs, a stable station): an epoch's raw state is a level
above ``"ok"`` with probability at most ``p = alpha``; ``k`` of ``m`` such epochs have
probability ``P = sum_{j>=k} C(m, j) p^j (1 - p)^(m - j)`` (:func:`false_entry_rate`),
about ``C(m, k) p^k``. A network of ``S`` stations with ``E`` epochs a year enters a
false level about ``S E P`` times a year: ``alpha = 0.05``, 12 stations, daily epochs:
k = m = 1 gives 219 a year, 3 of 5 gives 5.1, 4 of 6 gives 0.38.

All functions are pure: a service stores what they return.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import scipy.stats

from geodesy.exceptions import OptionError
from geodesy.monitoring.states import LEVELS, State

SEVERITY = {level: k for k, level in enumerate(LEVELS)}
"""Rank of each level (``"ok"`` 0 ... ``"alarm"`` 3)."""


@dataclass(frozen=True)
class Persistence:
    """``epochs`` (k) of the last ``of`` (m) epochs decide a level (1 of 1: no holding).

    Examples
    --------
    >>> Persistence.parse("3/5")
    Persistence(epochs=3, of=5)
    >>> Persistence(6, 5)
    Traceback (most recent call last):
    ...
    geodesy.exceptions.OptionError: persistence: need 1 <= epochs <= of, got 6 of 5.
    """

    epochs: int = 1
    of: int = 1

    def __post_init__(self) -> None:
        ok = all(isinstance(v, int) and not isinstance(v, bool) for v in (self.epochs, self.of))
        if not (ok and 1 <= self.epochs <= self.of):
            raise OptionError(
                f"persistence: need 1 <= epochs <= of, got {self.epochs!r} of {self.of!r}."
            )

    @classmethod
    def parse(cls, text: str) -> Persistence:
        """``"3/5"`` -> ``Persistence(3, 5)``."""
        k, sep, m = text.partition("/")
        try:
            if not sep:
                raise ValueError(text)
            return cls(int(k), int(m))
        except ValueError:
            raise OptionError(f"persistence: expected K/M (e.g. 3/5), got {text!r}.") from None


DEFAULT_PERSISTENCE = Persistence(3, 5)
"""Chosen on the sample network (``geodesy.samples.synthetic_monitoring_epochs``, alpha
0.001): 43 state changes in 299 epochs with 1 of 1 (20 of them ``S04``'s, 10 ``S05``'s,
both stable), 3 with 3 of 5 (``S03`` creeping, ``S07`` stepping: alarmed at the third
epoch after its step). 2 of 3 does as well there, but at alpha 0.05 a stable network
enters a false level 6 times as often (:func:`false_entry_rate`)."""


@dataclass(frozen=True)
class Held:
    """A station's held state at one epoch.

    Attributes
    ----------
    state : str
        What is shown: the held level, or the epoch's non-level state (``"no_data"``,
        ``"training"``, ``"no_model"``).
    level : str
        The held level (what the next epoch starts from).
    run_start : int or None
        Where the held level changed at this epoch: the index (into the series given)
        of the first of the ``k`` latest epochs that reach the new level (the epoch
        itself when the level went down). None where it did not change.
    """

    state: State
    level: State
    run_start: int | None = None


def hold_states(
    raw: Sequence[State],
    persistence: Persistence,
    *,
    initial: State = "ok",
    context: int = 0,
) -> tuple[Held, ...]:
    """The held states of a station's series of raw states (in epoch order).

    Parameters
    ----------
    raw : sequence of str
        The station's raw states, one per epoch.
    persistence : Persistence
    initial : str
        The held level before the first epoch that is returned.
    context : int
        The first ``context`` entries of ``raw`` are history only (they fill the window;
        the caller holds their states already, ``initial`` being the last): the result
        starts at ``raw[context]``.

    Returns
    -------
    tuple of Held
        ``len(raw) - context`` of them.

    Examples
    --------
    >>> raw = ["ok", "alarm", "ok", "alarm", "alarm", "ok", "ok", "ok"]
    >>> [h.state for h in hold_states(raw, Persistence(2, 3))]
    ['ok', 'ok', 'ok', 'alarm', 'alarm', 'alarm', 'ok', 'ok']
    """
    k, m = persistence.epochs, persistence.of
    window: list[int] = [i for i in range(context) if raw[i] in SEVERITY][-m:]
    level = initial
    out = []
    for i in range(context, len(raw)):
        state = raw[i]
        if state not in SEVERITY:
            out.append(Held(state, level))
            continue
        window = [*window[-(m - 1) :], i] if m > 1 else [i]
        ranks = sorted((SEVERITY[raw[j]] for j in window), reverse=True)
        reached = LEVELS[ranks[k - 1]] if len(ranks) >= k else "ok"  # k-th highest
        held_still = sum(r >= SEVERITY[level] for r in ranks) >= k
        new = reached if SEVERITY[reached] > SEVERITY[level] or not held_still else level
        start = None
        if new != level:
            if SEVERITY[new] > SEVERITY[level]:
                start = [j for j in window if SEVERITY[raw[j]] >= SEVERITY[new]][-k]
            else:
                start = i
        level = new
        out.append(Held(level, level, start))
    return tuple(out)


def false_entry_rate(alpha: float, persistence: Persistence) -> float:
    """Probability that a stable station's last ``m`` epochs put it over ``"ok"``: ``k`` or
    more of ``m`` independent epochs each over with probability ``alpha``."""
    k, m = persistence.epochs, persistence.of
    return float(scipy.stats.binom.sf(k - 1, m, alpha))
