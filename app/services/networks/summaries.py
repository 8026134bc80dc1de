"""Each station's running summary (held state, its window, velocity sums) and the alerts of
a new epoch."""

from __future__ import annotations

import uuid
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from sqlalchemy import delete as sa_delete
from sqlalchemy import insert, select, update
from sqlalchemy.orm import Session

from app.db import Alert, Network, StationEpoch, StationSummary, now
from app.services.networks.rows import _displacement_mm
from geodesy._typing import FloatArray
from geodesy.monitoring import SEVERITY, Persistence, State, hold_states


def _new_alert(
    net: Network,
    station: str,
    at: float,
    state: str,
    before: str,
    d_mm: Sequence[float] | FloatArray,
    run_start: float,
) -> Alert:
    return Alert(
        id=uuid.uuid4().hex,
        network_id=net.id,
        station=station,
        epoch=at,
        state=state,
        previous_state=before,
        run_start_epoch=run_start,
        displacement_mm=[float(v) for v in d_mm],
        created=now(),
        delivery="pending" if net.webhook_url else "none",
        delivery_attempts=0,
    )


@dataclass(frozen=True)
class _Window:
    """A station's held level and the raw states of its last epochs with a level (the
    ``m - 1`` the next epoch's window needs), as its summary keeps them."""

    level: State
    raw: tuple[tuple[float, State], ...] = ()

    @classmethod
    def of(
        cls, level: State, levelled: Sequence[tuple[float, State]], persistence: Persistence
    ) -> _Window:
        """The window after epochs whose raw levels are ``levelled``: the last m - 1."""
        keep = persistence.of - 1
        return cls(level, tuple(levelled[-keep:]) if keep else ())

    def after(self, epoch: float, raw: State, level: State, persistence: Persistence) -> _Window:
        entries = (*self.raw, (epoch, raw)) if raw in SEVERITY else self.raw
        return _Window.of(level, entries, persistence)

    def as_json(self) -> dict[str, Any]:
        return {"level": self.level, "raw": [[e, r] for e, r in self.raw]}


def _window_of(x: StationSummary | _Summary | None) -> _Window:
    if x is None:
        return _Window("ok")
    if x.window:
        return _Window(x.window["level"], tuple((e, r) for e, r in x.window["raw"]))
    # a summary from before persistence (decided 1 of 1): its latest state
    return _Window(x.latest_state if x.latest_state in SEVERITY else "ok")


def _redecide(
    s: Session, net: Network, station: str, key: int, persistence: Persistence
) -> tuple[list[Alert], list[Alert]]:
    """A station's held states and alerts from the epoch ``key`` on, decided again from its
    whole series (after a backfill): the alerts at ``key``, and those after it."""
    rows = s.scalars(
        select(StationEpoch)
        .where(StationEpoch.network_id == net.id, StationEpoch.station == station)
        .order_by(StationEpoch.epoch_key)
    ).all()
    raw = [cast(State, r.raw_state or r.state) for r in rows]
    held = hold_states(raw, persistence)
    at = next(r.epoch for r in rows if r.epoch_key == key)
    s.execute(
        sa_delete(Alert).where(
            Alert.network_id == net.id, Alert.station == station, Alert.epoch >= at
        )
    )
    here: list[Alert] = []
    later: list[Alert] = []
    level: State = "ok"
    for r, h in zip(rows, held, strict=True):
        if r.epoch_key >= key and h.level != level:
            start = r.epoch if h.run_start is None else rows[h.run_start].epoch
            alert = _new_alert(net, station, r.epoch, h.level, level, _displacement_mm(r), start)
            (here if r.epoch_key == key else later).append(alert)
        r.state = h.state
        level = h.level
    s.add_all([*here, *later])
    summary = s.get(StationSummary, (net.id, station))
    if summary is not None:
        levelled = [(r.epoch, x) for r, x in zip(rows, raw, strict=True) if x in SEVERITY]
        summary.window = _Window.of(level, levelled, persistence).as_json()
        summary.latest_state = held[-1].state
    return here, later


def _weighted_sums(t: float, d: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """What an epoch ``t`` (yr from the reference) adds to the stations' velocity-fit sums
    (n, 18): ``w, w t, w t^2, w d, w d t, w d^2`` per component, ``d`` and ``sd`` (n, 3) in
    mm, ``w = 1 / sd^2`` (no weight for a sigma of 0)."""
    w = np.where(sd > 0, 1.0 / np.where(sd > 0, sd, 1.0) ** 2, 0.0)
    return np.concatenate([w, w * t, w * t * t, w * d, w * d * t, w * d * d], axis=1)


@dataclass
class _Summary:
    """A :class:`StationSummary` row as an ingest reads and writes it: plain values, written
    back by :func:`_store_summaries` (``new``: an insert, else an update)."""

    network_id: str
    station: str
    latest_key: int
    latest_state: str
    count: int
    t_min: float
    t_max: float
    sums: list[float]
    window: dict[str, Any] | None
    new: bool = False


_SUMMARY_COLUMNS = tuple(c.name for c in StationSummary.__table__.columns)


def _summaries(s: Session, network_id: str, stations: Sequence[str]) -> dict[str, _Summary]:
    """The summaries of ``stations`` (those that have one), by station, as plain values."""
    columns = [getattr(StationSummary, c) for c in _SUMMARY_COLUMNS]
    query = select(*columns).where(
        StationSummary.network_id == network_id, StationSummary.station.in_(stations)
    )
    return {row.station: _Summary(**row._mapping) for row in s.execute(query)}


def _store_summaries(s: Session, summaries: Iterable[_Summary]) -> None:
    """Write ``summaries`` back: one executemany of the new ones, one of the others (by
    primary key)."""
    rows: dict[bool, list[dict[str, Any]]] = {True: [], False: []}
    for x in summaries:
        rows[x.new].append({c: getattr(x, c) for c in _SUMMARY_COLUMNS})
    if rows[True]:
        s.execute(insert(StationSummary), rows[True])
    if rows[False]:
        s.execute(update(StationSummary), rows[False])
    # a summary the session holds as an object (a re-decision earlier in this transaction)
    # is read again from the rows
    for obj in list(s.identity_map.values()):
        if isinstance(obj, StationSummary):
            s.expire(obj)


def _accumulate(
    summaries: dict[str, _Summary],
    net: Network,
    station: str,
    key: int,
    state: str,
    t: float,
    add: list[float],
) -> _Summary:
    """Add one epoch (``t`` yr from the reference, its :func:`_weighted_sums` ``add``, the
    station's ``state`` there) to a station's summary, and return the summary."""
    x = summaries.get(station)
    if x is None:
        x = _Summary(net.id, station, key, state, 0, t, t, [0.0] * 18, None, new=True)
        summaries[station] = x
    x.sums = [a + b for a, b in zip(x.sums, add, strict=True)]
    x.count += 1
    x.t_min, x.t_max = min(x.t_min, t), max(x.t_max, t)
    if key >= x.latest_key:
        x.latest_key, x.latest_state = key, state
    return x
