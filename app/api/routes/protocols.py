"""Bundled protocols, and validation of a protocol given as YAML."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from app.api.deps import CurrentExperimenter, ProtocolsDep
from app.api.schemas import ProtocolSummary, ProtocolValidateIn
from app.api.views import blinding_problems
from app.controllers.registry import study_variants, unavailable
from app.db.errors import NotFound
from app.db.studies import storage_problems
from app.study.protocol import Protocol, ProtocolError, parse_protocol, protocol_hash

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


def usable_protocol(protocol: Protocol, source: str) -> Protocol:
    """`protocol` if a study can run it: storable, and blind for the participant (else 422)."""
    problems = storage_problems(protocol) + blinding_problems(protocol)
    problems += [
        f"controllers: {name!r} is not an available controller (shipped: {sorted(study_variants())})"
        for name in unavailable(protocol.controllers)
    ]
    if problems:
        raise ProtocolError(source, problems)
    return protocol


def uploaded_protocol(text: str, source: str) -> Protocol:
    """Parse protocol YAML sent by a client; every way it can be wrong is a ProtocolError (422)."""
    try:
        protocol = parse_protocol(text, source=source)
    except ProtocolError:
        raise
    except RecursionError:
        raise ProtocolError(source, ["YAML: nested too deeply"]) from None
    except (ValueError, TypeError) as exc:
        # YAML tags the loader resolves itself (!!int 'x', !!timestamp 2020-13-01) or unhashable keys.
        raise ProtocolError(source, [f"YAML: {exc}"]) from None
    return usable_protocol(protocol, source)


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
    return summary(uploaded_protocol(body.yaml, source="protocol"))
