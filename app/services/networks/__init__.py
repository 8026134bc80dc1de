"""Monitoring networks: :class:`NetworkService` (:mod:`.service`) built from the ingest
(:mod:`.ingest`), the queries (:mod:`.queries`) and their shared state (:mod:`.base`), over
the stored rows (:mod:`.rows`) and the stations' running summaries (:mod:`.summaries`)."""

from app.services.networks.queries import series_csv
from app.services.networks.rows import alert_out
from app.services.networks.service import NetworkService

__all__ = ["NetworkService", "alert_out", "series_csv"]
