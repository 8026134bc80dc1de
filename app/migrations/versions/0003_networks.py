"""Monitoring networks: networks, their epochs, one row per station and epoch, alerts.

Revision ID: 0003
Revises: 0002
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "networks",
        sa.Column("id", sa.String(32), primary_key=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("options", sa.JSON(), nullable=False),
        sa.Column("thresholds", sa.JSON(), nullable=False),
        sa.Column("reference_dataset", sa.String(32), nullable=True),
        sa.Column("reference_epoch", sa.Float(), nullable=True),
        sa.Column("webhook_url", sa.String(2000), nullable=True),
        sa.Column("created", sa.DateTime(timezone=True), nullable=False),
    )
    op.create_table(
        "network_epochs",
        sa.Column("network_id", sa.String(32), primary_key=True),
        sa.Column("epoch_key", sa.BigInteger(), primary_key=True),
        sa.Column("epoch", sa.Float(), nullable=False),
        sa.Column("dataset_id", sa.String(32), nullable=False),
        sa.Column("parameters", sa.JSON(), nullable=True),
        sa.Column("axes", sa.String(8), nullable=True),
        sa.Column("created", sa.DateTime(timezone=True), nullable=False),
    )
    op.create_table(
        "station_epochs",
        sa.Column("network_id", sa.String(32), primary_key=True),
        sa.Column("station", sa.String(64), primary_key=True),
        sa.Column("epoch_key", sa.BigInteger(), primary_key=True),
        sa.Column("epoch", sa.Float(), nullable=False),
        sa.Column("state", sa.String(16), nullable=False),
        sa.Column("d1_mm", sa.Float(), nullable=False),
        sa.Column("d2_mm", sa.Float(), nullable=False),
        sa.Column("d3_mm", sa.Float(), nullable=False),
        sa.Column("s1_mm", sa.Float(), nullable=False),
        sa.Column("s2_mm", sa.Float(), nullable=False),
        sa.Column("s3_mm", sa.Float(), nullable=False),
        sa.Column("p_value", sa.Float(), nullable=False),
    )
    op.create_index("ix_station_epochs_epoch", "station_epochs", ["network_id", "epoch_key"])
    op.create_table(
        "station_summaries",
        sa.Column("network_id", sa.String(32), primary_key=True),
        sa.Column("station", sa.String(64), primary_key=True),
        sa.Column("latest_key", sa.BigInteger(), nullable=False),
        sa.Column("count", sa.Integer(), nullable=False),
        sa.Column("t_min", sa.Float(), nullable=False),
        sa.Column("t_max", sa.Float(), nullable=False),
        sa.Column("sums", sa.JSON(), nullable=False),
    )
    op.create_table(
        "alerts",
        sa.Column("id", sa.String(32), primary_key=True),
        sa.Column("network_id", sa.String(32), nullable=False, index=True),
        sa.Column("station", sa.String(64), nullable=False),
        sa.Column("epoch", sa.Float(), nullable=False),
        sa.Column("state", sa.String(16), nullable=False),
        sa.Column("previous_state", sa.String(16), nullable=False),
        sa.Column("displacement_mm", sa.JSON(), nullable=False),
        sa.Column("created", sa.DateTime(timezone=True), nullable=False),
        sa.Column("delivery", sa.String(16), nullable=False),
        sa.Column("delivery_attempts", sa.Integer(), nullable=False),
        sa.Column("delivery_error", sa.String(300), nullable=True),
    )


def downgrade() -> None:
    op.drop_table("alerts")
    op.drop_table("station_summaries")
    op.drop_index("ix_station_epochs_epoch", "station_epochs")
    op.drop_table("station_epochs")
    op.drop_table("network_epochs")
    op.drop_table("networks")
