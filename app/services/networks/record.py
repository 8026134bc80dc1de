"""Recording an epoch's analysis: the station rows, the held states, the summaries and
the alerts, as the state rules of :mod:`geodesy.monitoring` decide them."""

from __future__ import annotations

from typing import Any

import numpy as np
from sqlalchemy import insert
from sqlalchemy.orm import Session

from app.db import Alert, Network, NetworkEpoch, StationEpoch
from app.services.networks.base import NetworkBase
from app.services.networks.rows import _parameters_of, _persistence, _series_origin, _thresholds
from app.services.networks.summaries import (
    _accumulate,
    _new_alert,
    _redecide,
    _store_summaries,
    _summaries,
    _weighted_sums,
    _window_of,
)
from geodesy.deformation import DeformationResult
from geodesy.monitoring import Held, State, hold_states, station_states


class Recording(NetworkBase):
    """The write of one analysed epoch (shared by the ingest and the refits)."""

    def _record(
        self,
        s: Session,
        net: Network,
        key: int,
        epoch: float,
        dataset: str,
        result: DeformationResult,
        training: bool,
        *,
        new_row: bool,
    ) -> tuple[list[Alert], list[Alert]]:
        """Write an analysed epoch: its row (``new_row``, else update the stored one), the
        stations' rows, summaries and alerts. Returns the alerts of this epoch and those
        of later epochs decided again (a backfilled epoch changes what follows it).

        Each station's raw state is the library's (:func:`geodesy.monitoring.station_states`;
        ``"training"`` in the training window); its held state and the alerts come from
        :func:`geodesy.monitoring.hold_states` with the network's persistence.
        """
        states = station_states(result, _thresholds(net.thresholds))
        persistence = _persistence(net)
        parameters = _parameters_of(result)
        ids = [st.id for st in states]
        summaries = _summaries(s, net.id, ids)
        backfill = any(x.latest_key > key for x in summaries.values())
        if new_row:
            s.add(
                NetworkEpoch(
                    network_id=net.id,
                    epoch_key=key,
                    epoch=epoch,
                    dataset_id=dataset,
                    parameters=parameters,
                    axes=result.axes,
                )
            )
        else:
            row = s.get(NetworkEpoch, (net.id, key))
            assert row is not None
            row.parameters, row.axes = parameters, result.axes
        origin = _series_origin(net, epoch)
        # the weighted sums of every station's velocity fit, all stations at once
        sums = _weighted_sums(
            epoch - origin,
            np.array([st.displacement_mm for st in states]).reshape(-1, 3),
            np.array([st.sigma_mm for st in states]).reshape(-1, 3),
        ).tolist()
        alerts: list[Alert] = []
        rows: list[dict[str, Any]] = []
        for st, add in zip(states, sums, strict=True):
            raw: State = "training" if training else st.state
            d, sd = st.displacement_mm, st.sigma_mm
            window = _window_of(summaries.get(st.id))
            if backfill:  # decided below, from the station's whole series
                held = Held(raw, window.level)
            else:
                history = window.raw
                held = hold_states(
                    [r for _, r in history] + [raw],
                    persistence,
                    initial=window.level,
                    context=len(history),
                )[0]
                if held.level != window.level:
                    starts = [e for e, _ in history] + [epoch]
                    start = starts[held.run_start] if held.run_start is not None else epoch
                    alerts.append(_new_alert(net, st.id, epoch, held.level, window.level, d, start))
            rows.append(
                {
                    "network_id": net.id,
                    "station": st.id,
                    "epoch_key": key,
                    "epoch": epoch,
                    "state": held.state,
                    "raw_state": raw,
                    "displacement_1_mm": float(d[0]),
                    "displacement_2_mm": float(d[1]),
                    "displacement_3_mm": float(d[2]),
                    "sigma_1_mm": float(sd[0]),
                    "sigma_2_mm": float(sd[1]),
                    "sigma_3_mm": float(sd[2]),
                    "p_value": st.p_value,
                }
            )
            x = _accumulate(summaries, net, st.id, key, held.state, epoch - origin, add)
            if not backfill:
                x.window = window.after(epoch, raw, held.level, persistence).as_json()
        # executemanys outside the unit of work (50 ORM objects cost more to track than to
        # write); a later query of this transaction sees them like flushed objects
        s.execute(insert(StationEpoch), rows)
        _store_summaries(s, summaries.values())
        s.add_all(alerts)
        if not backfill:
            return alerts, []
        s.flush()
        redecided: list[Alert] = []
        for station in ids:
            now_, later = _redecide(s, net, station, key, persistence)
            alerts += now_
            redecided += later
        return alerts, redecided
