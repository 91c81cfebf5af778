"""Studies (a protocol snapshot with its hash) and pseudonymous participants."""

from __future__ import annotations

import secrets
from datetime import datetime

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db import audit
from app.db.errors import Conflict, NotFound
from app.db.models import Consent, Demographics, Participant, Study
from app.study.protocol import Protocol, protocol_hash

# No 0/O, 1/I/L: codes are read aloud and written on paper forms.
_CODE_ALPHABET = "23456789ABCDEFGHJKMNPQRSTUVWXYZ"

# What a stored study can hold and a live session can run; the protocol model checks the meaning.
MAX_CONTROLLERS = 32
MAX_TRIALS_PER_PRESENTATION = 20
MAX_DURATION_S = 24 * 3600.0
_TITLE_LENGTH = Study.__table__.c.title.type.length  # type: ignore[attr-defined]


def storage_problems(protocol: Protocol) -> list[str]:
    """Why `protocol` cannot back a study (empty when it can), each naming its field.

    Seeds are BIGINT columns, titles VARCHAR, and every trial is a row created when a session starts,
    so unbounded values would overflow a column or stall the server instead of failing cleanly.
    """
    problems: list[str] = []
    if not -(2**63) <= protocol.randomization.seed < 2**63:
        problems.append("randomization.seed: must fit in a signed 64-bit integer")
    if len(protocol.title) > _TITLE_LENGTH:
        problems.append(f"title: at most {_TITLE_LENGTH} characters")
    if len(protocol.controllers) > MAX_CONTROLLERS:
        problems.append(f"controllers: at most {MAX_CONTROLLERS}")
    for i, task in enumerate(protocol.tasks):
        if task.trials_per_controller_presentation > MAX_TRIALS_PER_PRESENTATION:
            limit = MAX_TRIALS_PER_PRESENTATION
            problems.append(f"tasks.{i}.trials_per_controller_presentation: at most {limit}")
        for field in ("familiarization_s", "trial_s"):
            if getattr(task, field) > MAX_DURATION_S:
                problems.append(f"tasks.{i}.{field}: at most {MAX_DURATION_S:.0f} s")
    problems += [f"{p}: must not contain NUL characters" for p in _paths_with_nul(protocol.model_dump())]
    return problems


def _paths_with_nul(value: object, path: str = "") -> list[str]:
    if isinstance(value, str):
        return [path] if "\x00" in value else []
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _paths_with_nul(v, f"{path}.{k}" if path else str(k))]
    if isinstance(value, list | tuple):
        return [p for i, v in enumerate(value) for p in _paths_with_nul(v, f"{path}.{i}")]
    return []


def create_study(
    session: Session, *, name: str, title: str | None, protocol: Protocol, actor: str, created_by: int | None
) -> Study:
    if session.scalar(select(Study).where(Study.name == name)):
        raise Conflict(f"a study named {name!r} exists")
    study = Study(
        name=name,
        title=title or protocol.title,
        layer=protocol.layer,
        protocol_name=protocol.name,
        protocol_snapshot=protocol.model_dump(mode="json"),
        protocol_hash=protocol_hash(protocol),
        seed=protocol.randomization.seed,
        created_by=created_by,
    )
    session.add(study)
    session.flush()
    audit.record(
        session,
        actor=actor,
        kind="study.created",
        study_id=study.id,
        protocol=protocol.name,
        protocol_hash=study.protocol_hash,
    )
    return study


def study_protocol(study: Study) -> Protocol:
    return Protocol.model_validate(study.protocol_snapshot)


def get_study(session: Session, study_id: int) -> Study:
    study = session.get(Study, study_id)
    if study is None:
        raise NotFound(f"no study {study_id}")
    return study


def list_studies(session: Session) -> list[Study]:
    return list(session.scalars(select(Study).order_by(Study.id)))


def _new_code(session: Session) -> str:
    while True:
        code = "P" + "".join(secrets.choice(_CODE_ALPHABET) for _ in range(6))
        if session.scalar(select(Participant).where(Participant.code == code)) is None:
            return code


def register_participant(
    session: Session,
    *,
    actor: str,
    age: int | None = None,
    sex: str | None = None,
    vr_experience: str | None = None,
    glasses: bool | None = None,
    consent_version: str | None = None,
    consent_given_at: datetime | None = None,
) -> Participant:
    participant = Participant(code=_new_code(session))
    session.add(participant)
    session.flush()
    session.add(
        Demographics(
            participant_id=participant.id, age=age, sex=sex, vr_experience=vr_experience, glasses=glasses
        )
    )
    if consent_version is not None and consent_given_at is not None:
        session.add(
            Consent(participant_id=participant.id, version=consent_version, given_at=consent_given_at)
        )
    # The audit log names the code only: identifying data stay in their own tables.
    audit.record(session, actor=actor, kind="participant.registered", code=participant.code)
    return participant


def get_participant(session: Session, code: str) -> Participant:
    participant = session.scalar(select(Participant).where(Participant.code == code))
    if participant is None:
        raise NotFound(f"no participant {code!r}")
    return participant


def list_participants(session: Session) -> list[Participant]:
    return list(session.scalars(select(Participant).order_by(Participant.id)))


def demographics_of(session: Session, participant: Participant) -> Demographics | None:
    return session.get(Demographics, participant.id)


def consents_of(session: Session, participant: Participant) -> list[Consent]:
    return list(
        session.scalars(select(Consent).where(Consent.participant_id == participant.id).order_by(Consent.id))
    )
