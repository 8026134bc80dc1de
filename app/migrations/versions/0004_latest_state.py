"""The state of each station at its latest epoch, kept in its summary.

An epoch ingested in order takes each station's previous state from here, not from one
primary-key lookup per station into ``station_epochs`` (the largest part of an ingest's
write: 14 ms of 23 for 50 stations on SQLite). Existing summaries are filled from the
rows of their latest epochs.

Revision ID: 0004
Revises: 0003
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.add_column(
        "station_summaries",
        sa.Column("latest_state", sa.String(16), nullable=False, server_default="ok"),
    )
    op.execute(
        "UPDATE station_summaries SET latest_state = COALESCE(("
        "SELECT e.state FROM station_epochs e WHERE e.network_id = station_summaries.network_id"
        " AND e.station = station_summaries.station"
        " AND e.epoch_key = station_summaries.latest_key), 'ok')"
    )


def downgrade() -> None:
    op.drop_column("station_summaries", "latest_state")
