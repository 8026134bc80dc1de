"""Webhook secrets: each network's key of its webhook signatures; the network an ingest
stored a dataset for.

A network made before gets a secret now when it has a webhook URL (its receiver learns it
from the operator: the secret is in the database, not in any earlier answer). A dataset
an ingest stores names its network, so that one the ingest never finished (its process
died) is found and removed (``DatasetStore.orphans``).

Revision ID: 0006
Revises: 0005
"""

from __future__ import annotations

import secrets

import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("networks") as batch:
        batch.add_column(sa.Column("webhook_secret", sa.String(64), nullable=True))
    with op.batch_alter_table("datasets") as batch:
        batch.add_column(sa.Column("network_id", sa.String(32), nullable=True))
    networks = sa.table(
        "networks", sa.column("id", sa.String), sa.column("webhook_url", sa.String),
        sa.column("webhook_secret", sa.String),
    )  # fmt: skip
    conn = op.get_bind()
    hooked = conn.execute(sa.select(networks.c.id).where(networks.c.webhook_url.is_not(None)))
    for (network_id,) in hooked.all():
        conn.execute(
            networks.update()
            .where(networks.c.id == network_id)
            .values(webhook_secret=secrets.token_hex(32))
        )


def downgrade() -> None:
    with op.batch_alter_table("datasets") as batch:
        batch.drop_column("network_id")
    with op.batch_alter_table("networks") as batch:
        batch.drop_column("webhook_secret")
