"""Studies: created from a bundled or uploaded protocol, which is snapshotted with its hash."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from app.api.deps import CurrentExperimenter, DbId, IdempotencyKey, ProtocolsDep, SessionDep, actor_of
from app.api.respond import commit_once
from app.api.routes.protocols import uploaded_protocol, usable_protocol
from app.api.schemas import StudyCreate, StudyDetail, StudyOut
from app.db.errors import Invalid, NotFound
from app.db.studies import create_study, get_study, list_studies

router = APIRouter(prefix="/studies", tags=["studies"])


@router.post("", status_code=201, response_model=StudyDetail, responses={409: {}, 422: {}})
def create_study_route(
    body: StudyCreate,
    request: Request,
    db: SessionDep,
    user: CurrentExperimenter,
    protocols: ProtocolsDep,
    idempotency_key: IdempotencyKey = None,
) -> JSONResponse:
    """Create a study from a bundled protocol (`protocol`) or from YAML (`protocol_yaml`)."""
    if (body.protocol is None) == (body.protocol_yaml is None):
        raise Invalid("give exactly one of 'protocol' (a bundled name) or 'protocol_yaml'")
    if body.protocol is not None:
        if body.protocol not in protocols:
            raise NotFound(f"no bundled protocol {body.protocol!r}; available: {sorted(protocols)}")
        protocol = usable_protocol(protocols[body.protocol], source=f"protocol {body.protocol}")
    else:
        protocol = uploaded_protocol(body.protocol_yaml or "", source="protocol_yaml")

    def action() -> tuple[int, StudyDetail]:
        study = create_study(
            db, name=body.name, title=body.title, protocol=protocol, actor=actor_of(user), created_by=user.id
        )
        return 201, StudyDetail.model_validate(study)

    return commit_once(
        db, actor=actor_of(user), key=idempotency_key, request=request, body=body, action=action
    )


@router.get("", response_model=list[StudyOut])
def read_studies(db: SessionDep, _user: CurrentExperimenter) -> list[StudyOut]:
    """All studies."""
    return [StudyOut.model_validate(s) for s in list_studies(db)]


@router.get("/{study_id}", response_model=StudyDetail, responses={404: {}})
def read_study(study_id: DbId, db: SessionDep, _user: CurrentExperimenter) -> StudyDetail:
    """One study with its protocol snapshot."""
    return StudyDetail.model_validate(get_study(db, study_id))
