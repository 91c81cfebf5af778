"""Typed SQLAlchemy 2 tables: studies, participants, sessions, blocks, comparisons, trials, safety
events, points, accounts, audit events and idempotency records."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    DateTime,
    Float,
    ForeignKey,
    Index,
    MetaData,
    String,
    Text,
    UniqueConstraint,
    text,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship
from sqlalchemy.types import TypeDecorator

# Stable constraint names keep migrations identical on SQLite and PostgreSQL.
NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


def utcnow() -> datetime:
    return datetime.now(UTC)


class UTCDateTime(TypeDecorator[datetime]):
    """Timezone-aware UTC datetimes on both back ends (SQLite stores naive values)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime; use UTC-aware datetimes")
        # SQLite keeps the wall-clock digits and drops the offset: store every value in UTC.
        return value.astimezone(UTC)

    def process_result_value(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is not None and value.tzinfo is None:
            return value.replace(tzinfo=UTC)
        return value


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)
    type_annotation_map = {datetime: UTCDateTime(), dict[str, Any]: JSON(), list[Any]: JSON()}


class Experimenter(Base):
    __tablename__ = "experimenters"

    id: Mapped[int] = mapped_column(primary_key=True)
    username: Mapped[str] = mapped_column(String(64), unique=True)
    password_hash: Mapped[str] = mapped_column(String(255))
    # May read identifying data (demographics, consent) and manage accounts.
    is_admin: Mapped[bool] = mapped_column(default=False)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class ApiToken(Base):
    """Experimenter bearer tokens; only the SHA-256 of the token is stored."""

    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(primary_key=True)
    experimenter_id: Mapped[int] = mapped_column(ForeignKey("experimenters.id", ondelete="CASCADE"))
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    expires_at: Mapped[datetime]
    revoked: Mapped[bool] = mapped_column(default=False)

    experimenter: Mapped[Experimenter] = relationship()


class Study(Base):
    __tablename__ = "studies"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(100), unique=True)
    title: Mapped[str] = mapped_column(String(200))
    layer: Mapped[str] = mapped_column(String(8))
    protocol_name: Mapped[str] = mapped_column(String(100))
    # The protocol as it was when the study was created, and its hash: later edits of the YAML
    # never change a running study.
    protocol_snapshot: Mapped[dict[str, Any]]
    protocol_hash: Mapped[str] = mapped_column(String(64))
    seed: Mapped[int] = mapped_column(BigInteger)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    created_by: Mapped[int | None] = mapped_column(ForeignKey("experimenters.id"))


class Participant(Base):
    """A pseudonymous participant; identifying data live in the two tables below."""

    __tablename__ = "participants"

    id: Mapped[int] = mapped_column(primary_key=True)
    code: Mapped[str] = mapped_column(String(16), unique=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class Demographics(Base):
    __tablename__ = "demographics"

    participant_id: Mapped[int] = mapped_column(
        ForeignKey("participants.id", ondelete="CASCADE"), primary_key=True
    )
    age: Mapped[int | None]
    sex: Mapped[str | None] = mapped_column(String(32))
    vr_experience: Mapped[str | None] = mapped_column(String(32))
    glasses: Mapped[bool | None]


class Consent(Base):
    __tablename__ = "consents"

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id", ondelete="CASCADE"))
    version: Mapped[str] = mapped_column(String(32))
    given_at: Mapped[datetime]


class StudySession(Base):
    """One participant's run through one study."""

    __tablename__ = "sessions"
    __table_args__ = (UniqueConstraint("study_id", "participant_id", name="uq_sessions_study_participant"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id"))
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"))
    status: Mapped[str] = mapped_column(String(16), default="active")  # active | finished
    participant_token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[datetime | None]

    study: Mapped[Study] = relationship()
    participant: Mapped[Participant] = relationship()
    blocks: Mapped[list[TaskBlock]] = relationship(
        back_populates="session", order_by="TaskBlock.position", cascade="all, delete-orphan"
    )


class TaskBlock(Base):
    """One task of a session: familiarization, then the knockout comparisons."""

    __tablename__ = "task_blocks"
    __table_args__ = (UniqueConstraint("session_id", "position", name="uq_task_blocks_session_position"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    position: Mapped[int]
    task: Mapped[str] = mapped_column(String(64))
    seed: Mapped[int] = mapped_column(BigInteger)
    controller_order: Mapped[list[Any]]
    status: Mapped[str] = mapped_column(String(16), default="pending")  # pending | active | finished

    session: Mapped[StudySession] = relationship(back_populates="blocks")
    comparisons: Mapped[list[Comparison]] = relationship(
        back_populates="block", order_by="Comparison.index", cascade="all, delete-orphan"
    )
    trials: Mapped[list[Trial]] = relationship(
        back_populates="block", order_by="Trial.sequence", cascade="all, delete-orphan"
    )


class Comparison(Base):
    __tablename__ = "comparisons"
    __table_args__ = (
        # The knockout has one live comparison per index; a second one (from a lost race) is refused.
        Index(
            "uq_comparisons_live_block_index",
            "block_id",
            "index",
            unique=True,
            sqlite_where=text("voided_at IS NULL"),
            postgresql_where=text("voided_at IS NULL"),
        ),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    block_id: Mapped[int] = mapped_column(ForeignKey("task_blocks.id", ondelete="CASCADE"), index=True)
    index: Mapped[int]
    incumbent: Mapped[str] = mapped_column(String(64))
    challenger: Mapped[str] = mapped_column(String(64))
    first: Mapped[str] = mapped_column(String(64))
    second: Mapped[str] = mapped_column(String(64))
    first_label: Mapped[str] = mapped_column(String(16))
    second_label: Mapped[str] = mapped_column(String(16))
    answer: Mapped[str | None] = mapped_column(String(8))
    winner: Mapped[str | None] = mapped_column(String(64))
    drawn: Mapped[bool] = mapped_column(default=False)
    answered_at: Mapped[datetime | None]
    # Set when an undo withdrew the answer that opened this comparison; kept, never deleted.
    voided_at: Mapped[datetime | None]

    block: Mapped[TaskBlock] = relationship(back_populates="comparisons")


class Trial(Base):
    __tablename__ = "trials"

    id: Mapped[int] = mapped_column(primary_key=True)
    block_id: Mapped[int] = mapped_column(ForeignKey("task_blocks.id", ondelete="CASCADE"), index=True)
    comparison_id: Mapped[int | None] = mapped_column(
        ForeignKey("comparisons.id", ondelete="CASCADE"), index=True
    )
    sequence: Mapped[int]  # order within the block
    kind: Mapped[str] = mapped_column(String(16))  # familiarization | comparison
    presentation: Mapped[int | None]  # 1 = first, 2 = second within its comparison
    repeat: Mapped[int] = mapped_column(default=0)
    controller: Mapped[str | None] = mapped_column(String(64))
    label: Mapped[str | None] = mapped_column(String(16))
    duration_s: Mapped[float] = mapped_column(Float)
    status: Mapped[str] = mapped_column(String(16), default="pending")  # pending|running|finished|aborted
    score: Mapped[float | None] = mapped_column(Float)
    max_score: Mapped[float | None] = mapped_column(Float)
    started_at: Mapped[datetime | None]
    finished_at: Mapped[datetime | None]
    abort_reason: Mapped[str | None] = mapped_column(Text)
    recording_path: Mapped[str | None] = mapped_column(Text)
    voided_at: Mapped[datetime | None]

    block: Mapped[TaskBlock] = relationship(back_populates="trials")


class SafetyEvent(Base):
    """An intervention of the brace's safety layer in a trial (envelope, watchdog, emergency stop)."""

    __tablename__ = "safety_events"

    id: Mapped[int] = mapped_column(primary_key=True)
    trial_id: Mapped[int] = mapped_column(ForeignKey("trials.id", ondelete="CASCADE"), index=True)
    t: Mapped[float] = mapped_column(Float)  # seconds since the trial started (the loop's clock)
    kind: Mapped[str] = mapped_column(String(32))  # app.brace.watchdog.SafetyEvent.kind
    detail: Mapped[str] = mapped_column(Text)
    at: Mapped[datetime] = mapped_column(default=utcnow)  # when it was stored


class Point(Base):
    """A task's point for one controller in one session (fractions when tied)."""

    __tablename__ = "points"
    __table_args__ = (UniqueConstraint("block_id", "controller", name="uq_points_block_controller"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    block_id: Mapped[int] = mapped_column(ForeignKey("task_blocks.id", ondelete="CASCADE"))
    controller: Mapped[str] = mapped_column(String(64))
    points: Mapped[float] = mapped_column(Float)


class NormalizedScore(Base):
    """Per session, task and controller: the mean of repeated trials and its normalized value."""

    __tablename__ = "normalized_scores"
    __table_args__ = (UniqueConstraint("session_id", "task", "controller", name="uq_normalized_scores_key"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    task: Mapped[str] = mapped_column(String(64))
    controller: Mapped[str] = mapped_column(String(64))
    trials: Mapped[int]
    mean_score: Mapped[float] = mapped_column(Float)
    normalized: Mapped[float] = mapped_column(Float)
    method: Mapped[str] = mapped_column(String(8))


class AuditEvent(Base):
    """Append-only log: one row per state change, written in the change's own transaction."""

    __tablename__ = "audit_events"

    id: Mapped[int] = mapped_column(primary_key=True)
    at: Mapped[datetime] = mapped_column(default=utcnow)
    actor: Mapped[str] = mapped_column(String(80))
    kind: Mapped[str] = mapped_column(String(64))
    study_id: Mapped[int | None] = mapped_column(ForeignKey("studies.id"))
    # Indexed: the audit trail is read per session.
    session_id: Mapped[int | None] = mapped_column(ForeignKey("sessions.id"), index=True)
    payload: Mapped[dict[str, Any]]


class IdempotencyRecord(Base):
    """The first response to a POST with a given key, replayed for repeats."""

    __tablename__ = "idempotency_records"
    __table_args__ = (UniqueConstraint("actor", "key", name="uq_idempotency_records_actor_key"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    actor: Mapped[str] = mapped_column(String(80))
    key: Mapped[str] = mapped_column(String(200))
    fingerprint: Mapped[str] = mapped_column(String(64))
    status_code: Mapped[int]
    response: Mapped[dict[str, Any]]
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
