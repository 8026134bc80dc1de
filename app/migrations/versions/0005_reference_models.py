"""Reference models and persistence of monitoring networks.

Networks get their reference model (``reference``: model, training window, noise) and
their ``persistence``; ``reference_models`` holds a network's fitted model; a station's
row keeps the raw state of its epoch beside the held one, a station's summary its held
level and the raw states of its last epochs (the persistence window), and an alert the
epoch its run started.

Revision ID: 0005
Revises: 0004
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("networks") as batch:
        batch.add_column(sa.Column("reference", sa.JSON(), nullable=True))
        batch.add_column(sa.Column("persistence", sa.JSON(), nullable=True))
    with op.batch_alter_table("station_epochs") as batch:
        batch.add_column(sa.Column("raw_state", sa.String(16), nullable=True))
    with op.batch_alter_table("alerts") as batch:
        batch.add_column(sa.Column("run_start_epoch", sa.Float(), nullable=True))
    with op.batch_alter_table("station_summaries") as batch:
        batch.add_column(sa.Column("window", sa.JSON(), nullable=True))
    op.create_table(
        "reference_models",
        sa.Column("network_id", sa.String(32), primary_key=True),
        sa.Column("fitted_key", sa.BigInteger(), nullable=False),
        sa.Column("model", sa.JSON(), nullable=False),
        sa.Column("created", sa.DateTime(timezone=True), nullable=False),
    )


def downgrade() -> None:
    op.drop_table("reference_models")
    with op.batch_alter_table("station_summaries") as batch:
        batch.drop_column("window")
    with op.batch_alter_table("alerts") as batch:
        batch.drop_column("run_start_epoch")
    with op.batch_alter_table("station_epochs") as batch:
        batch.drop_column("raw_state")
    with op.batch_alter_table("networks") as batch:
        batch.drop_column("persistence")
        batch.drop_column("reference")
