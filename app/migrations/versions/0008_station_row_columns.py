"""The station rows' columns named for what they hold: ``d1_mm`` ... ``s3_mm`` become
``displacement_1_mm`` ... ``sigma_3_mm``, component k of the network's axes (East, North,
Up; or x, y, z for local frames: the network's ``axes``).

Revision ID: 0008
Revises: 0007
"""

from __future__ import annotations

from alembic import op

revision = "0008"
down_revision = "0007"
branch_labels = None
depends_on = None

RENAMED = {
    **{f"d{k}_mm": f"displacement_{k}_mm" for k in (1, 2, 3)},
    **{f"s{k}_mm": f"sigma_{k}_mm" for k in (1, 2, 3)},
}


def upgrade() -> None:
    with op.batch_alter_table("station_epochs") as batch:
        for old, new in RENAMED.items():
            batch.alter_column(old, new_column_name=new)


def downgrade() -> None:
    with op.batch_alter_table("station_epochs") as batch:
        for old, new in RENAMED.items():
            batch.alter_column(new, new_column_name=old)
