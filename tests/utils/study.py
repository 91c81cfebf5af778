"""Factories that drive the REST API the way the dashboard does (TestClient or a real httpx.Client)."""

from __future__ import annotations

import random
import re
from collections.abc import Callable
from typing import Any

import httpx
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db.accounts import create_experimenter
from app.db.engine import make_engine, make_session_factory
from app.db.models import AuditEvent, Base

PASSWORD = "correct horse battery"
API = "/api/v1"
VR_TASKS = ["linear_pursuit", "arc_pursuit", "rapid_search", "rapid_search_avoidance"]
VR_CONTROLLERS = ["quadrant", "vector", "mlp", "lstm"]
EXO_CONTROLLERS = ["quadrant", "vector", "mlp"]

Auth = dict[str, str]
Json = dict[str, Any]


def make_experimenter(db_url: str, username: str = "alice", *, admin: bool = False) -> None:
    engine = make_engine(db_url)
    with make_session_factory(engine)() as session:
        create_experimenter(session, username=username, password=PASSWORD, is_admin=admin)
        session.commit()
    engine.dispose()


def login(client: httpx.Client, username: str = "alice", password: str = PASSWORD) -> Auth:
    r = client.post(f"{API}/auth/token", json={"username": username, "password": password})
    assert r.status_code == 200, r.text
    return {"Authorization": f"Bearer {r.json()['access_token']}"}


def create_study(client: httpx.Client, auth: Auth, protocol: str = "vr_four_tasks", name: str = "s1") -> Json:
    r = client.post(f"{API}/studies", json={"name": name, "protocol": protocol}, headers=auth)
    assert r.status_code == 201, r.text
    return r.json()


def register(client: httpx.Client, auth: Auth, **demographics: Any) -> str:
    r = client.post(f"{API}/participants", json=demographics, headers=auth)
    assert r.status_code == 201, r.text
    return r.json()["code"]


def start_session(client: httpx.Client, auth: Auth, study_id: int, code: str) -> Json:
    r = client.post(f"{API}/studies/{study_id}/sessions", json={"participant": code}, headers=auth)
    assert r.status_code == 201, r.text
    return r.json()


def new_session(client: httpx.Client, auth: Auth, protocol: str = "vr_four_tasks") -> Json:
    """A study (named after the protocol), a participant and its session."""
    study = create_study(client, auth, protocol, name=protocol.replace("_", "-"))
    return start_session(client, auth, study["id"], register(client, auth))


def next_step(client: httpx.Client, auth: Auth, session_id: int) -> Json:
    r = client.get(f"{API}/sessions/{session_id}/next", headers=auth)
    assert r.status_code == 200, r.text
    return r.json()


def start_trial(client: httpx.Client, auth: Auth, trial_id: int, **headers: str) -> Json:
    r = client.post(f"{API}/trials/{trial_id}/start", headers=auth | headers)
    assert r.status_code == 200, r.text
    return r.json()


def finish_trial(client: httpx.Client, auth: Auth, trial_id: int, body: Json, **headers: str) -> Json:
    r = client.post(f"{API}/trials/{trial_id}/finish", json=body, headers=auth | headers)
    assert r.status_code == 200, r.text
    return r.json()


def answer(client: httpx.Client, auth: Auth, comparison_id: int, value: str, **headers: str) -> Json:
    r = client.post(
        f"{API}/comparisons/{comparison_id}/answer", json={"answer": value}, headers=auth | headers
    )
    assert r.status_code == 200, r.text
    return r.json()


def score_body(trial: Json, rng: random.Random, max_score: float = 100.0) -> Json:
    """A finish body: a random score for a comparison trial, nothing for a familiarization."""
    if trial["kind"] != "comparison":
        return {}
    return {"score": float(rng.randint(0, int(max_score))), "max_score": max_score}


def run_session(
    client: httpx.Client,
    auth: Auth,
    session_id: int,
    rng: random.Random,
    *,
    answers: tuple[str, ...] = ("first", "second", "none"),
    max_score: float = 100.0,
    until: Callable[[Json], bool] | None = None,
    on_step: Callable[[Json], None] | None = None,
) -> list[Json]:
    """Drive a session with random scores and answers; returns the steps seen.

    Stops when the session is finished or, if given, before the first step for which `until` is true.
    """
    seen = []
    while True:
        step = next_step(client, auth, session_id)
        if on_step is not None:
            on_step(step)
        if until is not None and until(step):
            return seen
        seen.append(step)
        if step["kind"] == "finished":
            return seen
        if step["kind"] == "trial":
            trial = step["trial"]
            if trial["status"] == "pending":
                start_trial(client, auth, trial["id"])
            finish_trial(client, auth, trial["id"], score_body(trial, rng, max_score))
        else:
            answer(client, auth, step["comparison"]["id"], rng.choice(answers))


def export(client: httpx.Client, auth: Auth, study_id: int, kind: str, **params: Any) -> Any:
    r = client.get(f"{API}/studies/{study_id}/export/{kind}", params=params, headers=auth)
    assert r.status_code == 200, r.text
    return r.text if params.get("format") == "csv" else r.json()


def audit_kinds(client: httpx.Client, auth: Auth, session_id: int) -> list[str]:
    r = client.get(f"{API}/sessions/{session_id}/audit", headers=auth)
    assert r.status_code == 200, r.text
    return [e["kind"] for e in r.json()]


def row_counts(db_url: str) -> dict[str, int]:
    """Rows per table, to show that a request changed nothing."""
    engine = make_engine(db_url)
    try:
        with Session(engine) as session:
            return {
                t.name: session.scalar(select(func.count()).select_from(t)) or 0
                for t in Base.metadata.sorted_tables
            }
    finally:
        engine.dispose()


def audit_count(db_url: str) -> int:
    engine = make_engine(db_url)
    try:
        with Session(engine) as session:
            return session.scalar(select(func.count()).select_from(AuditEvent)) or 0
    finally:
        engine.dispose()


def points_by_rule(comparisons: list[Json]) -> dict[tuple[str, str], dict[str, float]]:
    """Each (participant, task)'s points, recomputed from exported comparisons by the protocol's rule.

    An oracle independent of the knockout module: the final comparison's winner takes the point,
    shared equally with both controllers of every no-preference answer in the chain that ends it.
    """
    chains: dict[tuple[str, str], list[Json]] = {}
    for c in comparisons:
        if not c["voided"]:
            chains.setdefault((c["participant"], c["task"]), []).append(c)
    points = {}
    for key, chain in chains.items():
        chain.sort(key=lambda c: c["comparison_index"])
        tied = {chain[-1]["winner"]}
        for c in reversed(chain):
            if c["answer"] != "none":
                break
            tied |= {c["first"], c["second"]}
        points[key] = {controller: 1 / len(tied) for controller in tied}
    return points


# Endpoints anyone may call: health, sign-in, and the participant's own view (its own token).
PUBLIC = {("GET", f"{API}/health"), ("POST", f"{API}/auth/token"), ("GET", f"{API}/participant/view")}
# Path parameters that are not database ids.
PATH_VALUES = {"kind": "trials", "name": "vr_four_tasks"}


def experimenter_routes(app) -> list[tuple[str, str]]:  # type: ignore[no-untyped-def]
    """Every (method, path) of the API's OpenAPI document except the public ones, with ids filled in."""
    routes = []
    for path, operations in app.openapi()["paths"].items():
        for method in operations:
            if (method.upper(), path) not in PUBLIC:
                names = re.findall(r"{(\w+)}", path)
                routes.append((method.upper(), path.format(**{n: PATH_VALUES.get(n, "1") for n in names})))
    assert len(routes) >= 20, routes
    return routes
