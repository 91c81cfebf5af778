"""one live comparison per knockout index; indexes for per-block and per-session reads

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-13
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op


revision = '0002'
down_revision = '0001'
branch_labels = None
depends_on = None


def upgrade() -> None:
    # Concurrent answers before this revision could open a comparison twice; refuse to guess which
    # one the study meant, and say where to look.
    duplicates = op.get_bind().execute(
        sa.text(
            'SELECT block_id, "index", COUNT(*) FROM comparisons WHERE voided_at IS NULL '
            'GROUP BY block_id, "index" HAVING COUNT(*) > 1'
        )
    ).all()
    if duplicates:
        found = ", ".join(f"block {b} index {i} ({n}x)" for b, i, n in duplicates)
        raise RuntimeError(
            f"comparisons opened more than once (void all but one by setting voided_at, then re-run): {found}"
        )
    op.create_index(
        'uq_comparisons_live_block_index',
        'comparisons',
        ['block_id', 'index'],
        unique=True,
        sqlite_where=sa.text('voided_at IS NULL'),
        postgresql_where=sa.text('voided_at IS NULL'),
    )
    op.create_index(op.f('ix_comparisons_block_id'), 'comparisons', ['block_id'], unique=False)
    op.create_index(op.f('ix_trials_block_id'), 'trials', ['block_id'], unique=False)
    op.create_index(op.f('ix_trials_comparison_id'), 'trials', ['comparison_id'], unique=False)
    op.create_index(op.f('ix_audit_events_session_id'), 'audit_events', ['session_id'], unique=False)


def downgrade() -> None:
    op.drop_index(op.f('ix_audit_events_session_id'), table_name='audit_events')
    op.drop_index(op.f('ix_trials_comparison_id'), table_name='trials')
    op.drop_index(op.f('ix_trials_block_id'), table_name='trials')
    op.drop_index(op.f('ix_comparisons_block_id'), table_name='comparisons')
    op.drop_index('uq_comparisons_live_block_index', table_name='comparisons')
