"""Monitoring networks: epochs arrive over time, each analysed against the network's
reference (one reference epoch, or each station's expected position from a reference
model, :mod:`geodesy.monitoring.reference`).

Every epoch is stored as a dataset; its analysis (:func:`geodesy.analyze_deformation`
with the network's options) gives one row per station in ``station_epochs`` (indexed
by network, station and epoch, so a time series is one query) with the raw state of the
epoch and the held one (:func:`geodesy.monitoring.hold_states` with the network's
persistence), and the alerts of the stations whose held state changed. This module
stores what the library decides. An ingest that fails leaves nothing: its dataset is
removed, and the epoch, station and alert rows are written in one transaction. A model
is fitted when the first epoch after its training window arrives, and again when an
epoch inside the window arrives later: every stored epoch is then analysed anew."""

from __future__ import annotations

import secrets
import uuid
from typing import Any

from sqlalchemy import select

from app.db import Network
from app.schemas import NetworkIn, NetworkOut, ReferenceIn
from app.services.errors import ConflictError, InvalidWebhookError, NotFoundError
from app.services.networks.queries import Queries
from app.services.networks.rows import _epoch_of
from app.services.networks.series_import import SeriesImports
from app.services.webhooks import WebhookTargetError, check_target
from geodesy.options import AnalysisOptions


class NetworkService(SeriesImports, Queries):
    """Networks, their epochs, states, series and alerts, in the service's database."""

    def create(self, req: NetworkIn) -> NetworkOut:
        """Store a new network; the answer carries its webhook secret, this once."""
        options = AnalysisOptions.from_mapping(req.options.model_dump())
        if req.webhook_url is not None:
            try:
                check_target(req.webhook_url, self.webhook_allow)
            except WebhookTargetError as err:
                raise InvalidWebhookError(str(err), field="webhook_url") from None
        ref = req.reference or ReferenceIn()
        ref_dataset = ref_epoch = None
        stored: dict[str, Any] | None = None
        if ref.model == "epoch" and ref.dataset is not None:
            sset = self.store.stations(ref.dataset, ref.epoch)
            ref_epoch = _epoch_of(sset.epoch, ref.epoch, "reference")
            ref_dataset = ref.dataset
        elif ref.model == "velocities" and ref.dataset is not None:
            self._solution(ref.dataset)  # a SINEX with every site's velocities, or an error
            stored = {"model": "velocities", "dataset": ref.dataset}
            ref_dataset = ref.dataset  # its positions draw the dashboard's plan
        elif ref.training is not None:
            window = ref.training.window()
            stored = {
                "model": ref.model,
                "training": {"start": window.start, "end": window.end},
                "noise": ref.noise,
            }
            if ref.refit_every_days is not None:
                stored["refit_every_days"] = ref.refit_every_days
        net = Network(
            id=uuid.uuid4().hex,
            name=req.name,
            options=options.as_dict(),
            thresholds=req.thresholds.model_dump(),
            reference_dataset=ref_dataset,
            reference_epoch=ref_epoch,
            reference=stored,
            persistence=req.persistence.model_dump(),
            webhook_url=req.webhook_url,
            webhook_secret=None if req.webhook_url is None else secrets.token_hex(32),
        )
        self.db.write(lambda s: s.add(net))
        return self.get(net.id).model_copy(update={"webhook_secret": net.webhook_secret})

    def by_name(self, name: str) -> NetworkOut:
        """The one network called ``name`` (the command line names networks).

        Raises
        ------
        NotFoundError
            No network of that name.
        ConflictError
            Several networks of that name (the service allows it).
        """
        with self.db.session() as s:
            nets = s.scalars(select(Network).where(Network.name == name)).all()
            if len(nets) > 1:
                ids = ", ".join(n.id for n in nets)
                raise ConflictError(f"{len(nets)} networks are named {name!r} (ids {ids})")
            if not nets:
                raise NotFoundError(f"no network named {name!r}")
            return self._out(s, nets[0])

    def all(self) -> list[NetworkOut]:
        with self.db.session() as s:
            nets = s.scalars(select(Network).order_by(Network.created, Network.id)).all()
            return [self._out(s, n) for n in nets]
