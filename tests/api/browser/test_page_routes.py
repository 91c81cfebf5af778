"""The dashboard's routes over HTTP: its pages and scripts, and the participant link's QR code."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.api.routes.pages import DASHBOARD_PAGES, STATIC_DIR, qr_svg
from tests.utils.study import Auth, new_session

# Routes that serve files and check one token: SQLite is enough.
pytestmark = pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)


@pytest.mark.parametrize(("path", "filename"), DASHBOARD_PAGES.items())
def test_each_dashboard_page_is_its_static_file(client: TestClient, path: str, filename: str) -> None:
    r = client.get(path)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert r.content == (STATIC_DIR / filename).read_bytes()
    assert r.headers["cache-control"] == "no-cache"


def test_scripts_and_styles_are_served_and_cannot_leave_static(client: TestClient) -> None:
    r = client.get("/static/js/api.js")
    assert r.status_code == 200 and r.content == (STATIC_DIR / "js" / "api.js").read_bytes()
    assert client.get("/static/css/dashboard.css").headers["content-type"].startswith("text/css")
    for path in ("/static/%2e%2e/pyproject.toml", "/static/..%2fREADME.md", "/static/js/", "/static/nope.js"):
        assert client.get(path).status_code == 404, path


def test_the_qr_code_encodes_the_participant_link(client: TestClient, auth: Auth) -> None:
    client.cookies.clear()  # the sign-in's cookie would authenticate every request below
    session = new_session(client, auth)
    other = new_session(client, auth, protocol="exo_symbol_wall")
    url = f"/sessions/{session['id']}/participant-qr.svg"
    token = {"X-Participant-Token": session["participant_token"]}

    r = client.get(url, headers=auth | token)
    assert r.status_code == 200 and r.headers["content-type"] == "image/svg+xml"
    link = f"{client.base_url}/participant/{session['participant_token']}"
    assert r.content == qr_svg(link)
    assert qr_svg(link) != qr_svg(link + "x")  # the code depends on the link

    assert client.get(url, headers=token).status_code == 401  # experimenters only
    assert client.get(url, headers=auth).status_code == 422  # the token is required
    assert client.get(url, headers=auth | {"X-Participant-Token": "nope"}).status_code == 404
    # Another session's token does not give this session's link.
    wrong = {"X-Participant-Token": other["participant_token"]}
    assert client.get(url, headers=auth | wrong).status_code == 404
