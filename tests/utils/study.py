"""Factories that drive the REST API the way the dashboard does."""

from __future__ import annotations

import random
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from app.db.accounts import create_experimenter
from app.db.engine import make_engine, make_session_factory

PASSWORD = "correct horse battery"


def make_experimenter(db_url: str, username: str = "alice", *, admin: bool = False) -> None:
    engine = make_engine(db_url)
    with make_session_factory(engine)() as session:
        create_experimenter(session, username=username, password=PASSWORD, is_admin=admin)
        session.commit()
    engine.dispose()


def login(client: TestClient, username: str = "alice") -> dict[str, str]:
    r = client.post("/api/v1/auth/token", json={"username": username, "password": PASSWORD})
    assert r.status_code == 200, r.text
    return {"Authorization": f"Bearer {r.json()['access_token']}"}


def create_study(client: TestClient, auth: dict[str, str], protocol: str = "vr_four_tasks", name: str = "s1") -> dict[str, Any]:
    r = client.post("/api/v1/studies", json={"name": name, "protocol": protocol}, headers=auth)
    assert r.status_code == 201, r.text
    return r.json()


def register(client: TestClient, auth: dict[str, str], **demographics: Any) -> str:
    r = client.post("/api/v1/participants", json=demographics, headers=auth)
    assert r.status_code == 201, r.text
    return r.json()["code"]


def start_session(client: TestClient, auth: dict[str, str], study_id: int, code: str) -> dict[str, Any]:
    r = client.post(f"/api/v1/studies/{study_id}/sessions", json={"participant": code}, headers=auth)
    assert r.status_code == 201, r.text
    return r.json()


def run_session(
    client: TestClient,
    auth: dict[str, str],
    session_id: int,
    rng: random.Random,
    *,
    answers: tuple[str, ...] = ("first", "second", "none"),
    max_score: float = 100.0,
) -> list[dict[str, Any]]:
    """Drive a session to its end with random scores and answers; returns the steps seen."""
    seen = []
    while True:
        step = client.get(f"/api/v1/sessions/{session_id}/next", headers=auth).json()
        seen.append(step)
        if step["kind"] == "finished":
            return seen
        if step["kind"] == "trial":
            trial = step["trial"]
            assert client.post(f"/api/v1/trials/{trial['id']}/start", headers=auth).status_code == 200
            body = {}
            if trial["kind"] == "comparison":
                body = {"score": float(rng.randint(0, int(max_score))), "max_score": max_score}
            r = client.post(f"/api/v1/trials/{trial['id']}/finish", json=body, headers=auth)
            assert r.status_code == 200, r.text
        else:
            r = client.post(
                f"/api/v1/comparisons/{step['comparison']['id']}/answer",
                json={"answer": rng.choice(answers)},
                headers=auth,
            )
            assert r.status_code == 200, r.text
