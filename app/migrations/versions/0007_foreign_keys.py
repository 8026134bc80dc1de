"""Foreign keys: every row of a network names a network that exists.

The epochs, station rows, summaries, reference model and alerts of a network go with it
(``ON DELETE CASCADE``); a dataset an ingest stored for a network forgets it
(``ON DELETE SET NULL``, the dataset stays). Rows that already name no network could not
be read through any network: they are removed first (a count is logged), as the
constraints would refuse them.

On SQLite the tables are rebuilt (batch mode) with ``PRAGMA foreign_keys`` off, which
:meth:`app.db.Database.upgrade` sets for the migration; the service's connections turn it
on.

Revision ID: 0007
Revises: 0006
"""

from __future__ import annotations

import logging

import sqlalchemy as sa
from alembic import op

revision = "0007"
down_revision = "0006"
branch_labels = None
depends_on = None

log = logging.getLogger("geodesy.db")

CASCADING = ("network_epochs", "station_epochs", "station_summaries", "reference_models", "alerts")


def _name(table: str) -> str:
    return f"fk_{table}_network_id"


def upgrade() -> None:
    conn = op.get_bind()
    known = sa.select(sa.table("networks", sa.column("id")).c.id)
    for table in CASCADING:
        rows = sa.table(table, sa.column("network_id"))
        gone = conn.execute(rows.delete().where(rows.c.network_id.not_in(known))).rowcount
        if gone:
            log.warning("%s: %d rows of no network removed", table, gone)
        with op.batch_alter_table(table) as batch:
            batch.create_foreign_key(
                _name(table), "networks", ["network_id"], ["id"], ondelete="CASCADE"
            )
    datasets = sa.table("datasets", sa.column("network_id"))
    conn.execute(
        datasets.update()
        .where(datasets.c.network_id.is_not(None), datasets.c.network_id.not_in(known))
        .values(network_id=None)
    )
    with op.batch_alter_table("datasets") as batch:
        batch.create_foreign_key(
            _name("datasets"), "networks", ["network_id"], ["id"], ondelete="SET NULL"
        )


def downgrade() -> None:
    for table in ("datasets", *CASCADING):
        with op.batch_alter_table(table) as batch:
            batch.drop_constraint(_name(table), type_="foreignkey")
