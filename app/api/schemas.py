"""Pydantic request and response bodies (the HTTP edge only)."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, StringConstraints
from pydantic import Strict as PydanticStrict

Name = Annotated[str, StringConstraints(pattern=r"^[a-z0-9][a-z0-9_-]{0,99}$")]
# Form text has no control characters (PostgreSQL cannot even store NUL).
PRINTABLE = r"^[^\x00-\x1f\x7f]*$"
ShortText = Annotated[str, StringConstraints(min_length=1, max_length=200, pattern=PRINTABLE)]
Code = Annotated[str, StringConstraints(pattern=r"^[A-Z0-9]{1,16}$")]
Tag = Annotated[str, StringConstraints(min_length=1, max_length=32, pattern=PRINTABLE)]
TaskName = Annotated[str, StringConstraints(max_length=64, pattern=r"^[a-z0-9]+(?:[-_][a-z0-9]+)*$")]


def _to_utc(value: datetime) -> datetime:
    if value.tzinfo is None:
        raise ValueError("needs a timezone, e.g. 2026-01-31T10:00:00Z")
    try:
        value = value.astimezone(UTC)
    except OverflowError:
        raise ValueError("is out of range") from None
    if not 1900 <= value.year <= 2999:
        raise ValueError("must lie between the years 1900 and 2999")
    return value


# An aware timestamp, stored in UTC (SQLite would otherwise keep local digits and drop the offset);
# JSON has no datetime type, so an ISO string is parsed even though bodies are otherwise strict.
UtcDatetime = Annotated[datetime, PydanticStrict(False), AfterValidator(_to_utc)]


class Strict(BaseModel):
    """Request bodies: no unknown fields, and no coercion ("3", true and 3.0 are not the integer 3)."""

    model_config = ConfigDict(extra="forbid", strict=True, ser_json_inf_nan="null")


class Message(BaseModel):
    detail: str


class LoginIn(Strict):
    username: Annotated[str, StringConstraints(min_length=1, max_length=64, pattern=PRINTABLE)]
    password: Annotated[str, StringConstraints(min_length=1, max_length=200)]


class TokenOut(BaseModel):
    access_token: str
    token_type: Literal["bearer"] = "bearer"
    expires_in: int


class ExperimenterOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    id: int
    username: str
    is_admin: bool


class ProtocolSummary(BaseModel):
    name: str
    title: str
    layer: str
    hash: str
    controllers: list[str]
    tasks: list[str]


class ProtocolValidateIn(Strict):
    yaml: Annotated[str, StringConstraints(min_length=1, max_length=100_000)]


class StudyCreate(Strict):
    name: Name
    title: ShortText | None = None
    protocol: Name | None = Field(default=None, description="name of a bundled protocol")
    protocol_yaml: Annotated[str, StringConstraints(min_length=1, max_length=100_000)] | None = Field(
        default=None, description="a protocol given as YAML text instead of a bundled name"
    )


class StudyOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    id: int
    name: str
    title: str
    layer: str
    protocol_name: str
    protocol_hash: str
    seed: int
    created_at: datetime


class StudyDetail(StudyOut):
    protocol_snapshot: dict[str, Any]


class ParticipantCreate(Strict):
    age: Annotated[int, Field(ge=0, le=130)] | None = None
    sex: Annotated[str, StringConstraints(max_length=32, pattern=PRINTABLE)] | None = None
    vr_experience: Literal["none", "some", "regular"] | None = None
    glasses: bool | None = None
    consent_version: Tag | None = None
    consent_given_at: UtcDatetime | None = None


class ParticipantOut(BaseModel):
    code: str
    created_at: datetime


class ParticipantDetail(ParticipantOut):
    age: int | None = None
    sex: str | None = None
    vr_experience: str | None = None
    glasses: bool | None = None
    consents: list[dict[str, Any]] = []


class SessionCreate(Strict):
    participant: Code


class TrialOut(BaseModel):
    id: int
    kind: str
    sequence: int
    presentation: int | None
    repeat: int
    label: str | None
    controller: str | None = Field(description="null when the experimenter is blinded")
    duration_s: float
    status: str
    score: float | None
    max_score: float | None


class ComparisonOut(BaseModel):
    id: int
    index: int
    first_label: str
    second_label: str
    answer: str | None
    first: str | None = Field(description="null when the experimenter is blinded")
    second: str | None
    winner: str | None
    drawn: bool


class StepOut(BaseModel):
    kind: Literal["trial", "answer", "finished"]
    task: str | None = None
    block: int | None = None
    trial: TrialOut | None = None
    comparison: ComparisonOut | None = None


class SessionOut(BaseModel):
    id: int
    study_id: int
    participant: str
    status: str
    created_at: datetime
    finished_at: datetime | None
    next: StepOut


class SessionCreated(SessionOut):
    participant_token: str = Field(description="shown once; gives the participant's page its blinded view")


class TrialFinish(Strict):
    score: Annotated[float, Field(allow_inf_nan=False)] | None = None
    max_score: Annotated[float, Field(allow_inf_nan=False)] | None = None


class TrialAbort(Strict):
    reason: ShortText


class AnswerIn(Strict):
    answer: Literal["first", "second", "none"]


class UndoIn(Strict):
    comparison_id: Annotated[int, Field(ge=1, le=2**31 - 1)] | None = Field(
        default=None,
        description="the answered comparison meant; 409 if another answer is the last (a double click)",
    )


class ParticipantView(BaseModel):
    """Everything a participant's client may know: labels and timing, never a controller."""

    status: Literal["waiting", "running", "answer", "finished"]
    task: str | None = None
    step: Literal["familiarization", "trial", "answer", "finished"]
    label: str | None = None
    duration_s: float | None = None
    time_left_s: float | None = None  # while a trial runs: from its start, so a reloaded page agrees
    labels: list[str] | None = None
    tasks_done: int
    tasks_total: int


class AuditOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)
    id: int
    at: datetime
    actor: str
    kind: str
    payload: dict[str, Any]
