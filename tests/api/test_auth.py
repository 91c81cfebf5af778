"""Access: experimenter tokens (bearer or cookie), their TTL and revocation, participant tokens, admins."""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import update

from app.db.engine import make_engine
from app.db.models import ApiToken, utcnow
from tests.utils.study import (
    API,
    PASSWORD,
    experimenter_routes,
    login,
    make_experimenter,
    new_session,
    register,
)


def test_every_other_endpoint_refuses_a_missing_or_bad_token(client) -> None:
    for method, path in experimenter_routes(client.app):
        for headers in ({}, {"Authorization": "Bearer not-a-token"}, {"Authorization": "Basic YWxpY2U6eA=="}):
            r = client.request(method, path, headers=headers)
            assert r.status_code == 401, (method, path, headers, r.text)
            assert r.json()["detail"]
        r = client.request(method, path, headers={"Cookie": "neckstudy_token=stale"})
        assert r.status_code == 401, (method, path)


def test_a_participant_token_is_forbidden_on_experimenter_endpoints(client, auth) -> None:
    session = new_session(client, auth)
    token = session["participant_token"]
    for method, path in experimenter_routes(client.app):
        r = client.request(method, path, headers={"Authorization": f"Bearer {token}"})
        assert r.status_code == 403, (method, path, r.text)
    client.cookies.set("neckstudy_token", token)
    try:
        assert client.get(f"{API}/studies").status_code == 403
    finally:
        client.cookies.clear()


def test_login_gives_a_bearer_token_and_the_dashboard_cookie(client, db_url) -> None:
    make_experimenter(db_url, "alice")
    assert (
        client.post(f"{API}/auth/token", json={"username": "alice", "password": "wrong"}).status_code == 401
    )
    assert (
        client.post(f"{API}/auth/token", json={"username": "nobody", "password": PASSWORD}).status_code == 401
    )
    r = client.post(f"{API}/auth/token", json={"username": "alice", "password": PASSWORD})
    assert r.status_code == 200 and r.json()["token_type"] == "bearer" and r.json()["expires_in"] == 12 * 3600
    assert (
        "httponly" in r.headers["set-cookie"].lower() and "samesite=strict" in r.headers["set-cookie"].lower()
    )
    # The cookie alone signs the dashboard in (the TestClient keeps it).
    assert client.get(f"{API}/auth/me").json()["username"] == "alice"
    client.cookies.clear()
    me = client.get(f"{API}/auth/me", headers={"Authorization": f"Bearer {r.json()['access_token']}"})
    assert me.status_code == 200 and me.json() == {
        "id": me.json()["id"],
        "username": "alice",
        "is_admin": False,
    }


def test_tokens_expire_after_their_ttl(client, auth, db_url) -> None:
    assert client.get(f"{API}/auth/me", headers=auth).status_code == 200
    engine = make_engine(db_url)
    with engine.begin() as conn:
        conn.execute(update(ApiToken).values(expires_at=utcnow() - timedelta(seconds=1)))
    engine.dispose()
    r = client.get(f"{API}/auth/me", headers=auth)
    assert r.status_code == 401 and r.json()["detail"] == "invalid or expired token"
    assert r.headers["www-authenticate"] == "Bearer"


def test_logout_revokes_the_token_it_was_called_with(client, auth, db_url) -> None:
    other = login(client, "alice")
    client.cookies.clear()
    r = client.post(f"{API}/auth/logout", headers=auth)
    assert r.status_code == 204
    assert client.get(f"{API}/auth/me", headers=auth).status_code == 401
    assert client.post(f"{API}/auth/logout", headers=auth).status_code == 401
    assert client.get(f"{API}/auth/me", headers=other).status_code == 200, "only the used token is revoked"
    # Signed in by cookie, with an unrelated Authorization header: the cookie's token is revoked.
    login(client, "alice")
    assert client.post(f"{API}/auth/logout", headers={"Authorization": "Basic eDp5"}).status_code == 204
    assert client.get(f"{API}/auth/me", headers=other).status_code == 200
    client.cookies.clear()


def test_demographics_need_an_admin(client, auth, admin_auth) -> None:
    code = register(
        client, auth, age=41, sex="f", consent_version="v2", consent_given_at="2026-01-31T10:00:00+02:00"
    )
    session = new_session(client, auth)
    study_id = session["study_id"]
    client.post(f"{API}/studies/{study_id}/sessions", json={"participant": code}, headers=auth)
    plain = client.get(f"{API}/participants/{code}", headers=auth)
    assert plain.status_code == 200 and "age" not in plain.json()
    for path in (
        f"{API}/participants/{code}?include_demographics=true",
        f"{API}/studies/{study_id}/export/trials?include_demographics=true",
        f"{API}/studies/{study_id}/export/participants",
        f"{API}/studies/{study_id}/export/participants?format=csv",
    ):
        r = client.get(path, headers=auth)
        assert r.status_code == 403 and "admin" in r.json()["detail"], path
    detail = client.get(f"{API}/participants/{code}?include_demographics=true", headers=admin_auth).json()
    assert detail["age"] == 41 and detail["sex"] == "f"
    # Stored in UTC: the offset is applied, not dropped.
    assert detail["consents"] == [{"version": "v2", "given_at": "2026-01-31T08:00:00+00:00"}]
    people = client.get(f"{API}/studies/{study_id}/export/participants", headers=admin_auth).json()
    assert {p["participant"]: p["age"] for p in people}[code] == 41
    rows = client.get(f"{API}/studies/{study_id}/export/trials?include_demographics=true", headers=admin_auth)
    assert {r["age"] for r in rows.json() if r["participant"] == code} == {41}
    # De-identified by default, whoever asks.
    default = client.get(f"{API}/studies/{study_id}/export/trials", headers=admin_auth).json()
    assert default and not {"age", "sex", "consent_version"} & set(default[0])


@pytest.mark.parametrize("where", ["header", "bearer", "query"])
def test_a_participant_token_reads_only_its_own_view(client, auth, where) -> None:
    mine = new_session(client, auth)
    other = client.post(
        f"{API}/studies/{mine['study_id']}/sessions",
        json={"participant": register(client, auth)},
        headers=auth,
    ).json()
    step = mine["next"]["trial"]
    client.post(f"{API}/trials/{step['id']}/start", headers=auth)

    def view(token: str):  # type: ignore[no-untyped-def]
        if where == "header":
            return client.get(f"{API}/participant/view", headers={"X-Participant-Token": token})
        if where == "bearer":
            return client.get(f"{API}/participant/view", headers={"Authorization": f"Bearer {token}"})
        return client.get(f"{API}/participant/view", params={"token": token})

    assert view(mine["participant_token"]).json()["status"] == "running"
    assert view(other["participant_token"]).json()["status"] == "waiting"
    assert view("forged").status_code == 401
    assert client.get(f"{API}/participant/view").status_code == 401
    # An experimenter's token is not a participant's.
    assert view(auth["Authorization"].removeprefix("Bearer ")).status_code == 401
