"""Bundled protocols, and validation of a protocol given as YAML."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from app.api.deps import CurrentExperimenter, ProtocolsDep
from app.api.schemas import ProtocolSummary, ProtocolValidateIn
from app.db.errors import NotFound
from app.study.protocol import Protocol, parse_protocol, protocol_hash

router = APIRouter(prefix="/protocols", tags=["protocols"])


def summary(p: Protocol) -> ProtocolSummary:
    return ProtocolSummary(
        name=p.name,
        title=p.title,
        layer=p.layer,
        hash=protocol_hash(p),
        controllers=list(p.controllers),
        tasks=[t.name for t in p.tasks],
    )


@router.get("", response_model=list[ProtocolSummary])
def read_protocols(protocols: ProtocolsDep, _user: CurrentExperimenter) -> list[ProtocolSummary]:
    """The protocols bundled with the server."""
    return [summary(p) for p in protocols.values()]


@router.get("/{name}", responses={404: {"description": "no such protocol"}})
def read_protocol(name: str, protocols: ProtocolsDep, _user: CurrentExperimenter) -> dict[str, Any]:
    """One bundled protocol, in full."""
    if name not in protocols:
        raise NotFound(f"no bundled protocol {name!r}; available: {sorted(protocols)}")
    return protocols[name].model_dump(mode="json")


@router.post(
    "/validate", response_model=ProtocolSummary, responses={422: {"description": "invalid protocol"}}
)
def validate_protocol(body: ProtocolValidateIn, _user: CurrentExperimenter) -> ProtocolSummary:
    """Check a protocol's YAML; errors name the field or line."""
    return summary(parse_protocol(body.yaml, source="protocol"))
