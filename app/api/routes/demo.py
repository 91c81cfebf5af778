"""The demo's progress: how far `neckstudy serve --demo` has seeded its studies (nothing on other servers)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel

from app.api.deps import CurrentExperimenter

router = APIRouter(prefix="/demo", tags=["demo"])


class DemoStudyStatus(BaseModel):
    name: str
    study_id: int
    done: int  # sessions finished
    total: int
    state: str  # waiting | seeding | done | stopped | failed
    error: str | None = None


class DemoStatus(BaseModel):
    enabled: bool  # the server was started with --demo
    participants_done: int  # sessions finished, over the demo's studies
    total: int
    running: bool
    studies: list[DemoStudyStatus]


@router.get("", response_model=DemoStatus)
def read_demo(request: Request, _user: CurrentExperimenter) -> DemoStatus:
    """How far the demo's seeding is: finished sessions of each demo study."""
    seeder = getattr(request.app.state, "demo", None)
    if seeder is None:
        return DemoStatus(enabled=False, participants_done=0, total=0, running=False, studies=[])
    return DemoStatus.model_validate({"enabled": True, **seeder.status()})
