"""The demo's progress (only on a server started with `neckstudy serve --demo`)."""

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
    participants_done: int  # sessions finished, over the demo's studies
    total: int
    running: bool
    studies: list[DemoStudyStatus]


@router.get("", response_model=DemoStatus)
def read_demo(request: Request, _user: CurrentExperimenter) -> DemoStatus:
    """How far the demo's seeding is: finished sessions of each demo study."""
    return DemoStatus.model_validate(request.app.state.demo.status())
