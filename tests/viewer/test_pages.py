"""The pages router: the installed viser client at /viewer, the participant's page and its port."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.api.routes.pages import VIEWER_BUILD, set_viewer_lookup
from tests.viewer.synthetic import CONTROLLER_NAMES

# The pages run one token query, the same on every back end: SQLite is enough.
pytestmark = pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)


@pytest.fixture
def client(app):  # type: ignore[no-untyped-def]
    with TestClient(app) as test_client:
        yield test_client


@pytest.mark.parametrize("path", ["/viewer", "/viewer/", "/viewer/index.html"])
def test_viewer_is_the_installed_client_build(client: TestClient, path: str) -> None:
    r = client.get(path, params={"websocket": "ws://127.0.0.1:1", "hideViserLogo": ""})
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    assert r.content == (VIEWER_BUILD / "index.html").read_bytes()


@pytest.mark.parametrize(
    "path",
    [
        "/viewer/%2e%2e/package.json",  # ../ encoded: the client sources sit next to the build
        "/viewer/..%2f..%2f__init__.py",
        "/viewer/%2e%2e%5cpackage.json",  # backslash
        "/viewer/.%2findex.html",
        "/viewer/missing.js",
        "/viewer/assets/",
    ],
)
def test_viewer_assets_cannot_leave_the_build(client: TestClient, path: str) -> None:
    assert client.get(path).status_code == 404


def test_participant_page_needs_a_session_token(client: TestClient) -> None:
    r = client.get("/participant/not-a-token")
    assert r.status_code == 404
    assert "not valid" in r.text
    assert client.get("/participant/not-a-token/viewer").status_code == 404


def test_participant_page_embeds_a_locked_viewer(client: TestClient, study_session) -> None:  # type: ignore[no-untyped-def]
    _auth, session = study_session
    r = client.get(f"/participant/{session['participant_token']}")
    assert r.status_code == 200
    page = r.text
    assert '<iframe id="viewer"' in page and 'tabindex="-1"' in page and 'style="pointer-events:none"' in page
    assert "addEventListener(type, swallow, true)" in page  # capture-phase key handlers
    assert "/api/v1/participant/view" in page and "X-Participant-Token" in page
    assert 'viewerSrc("/api/v1/participant/viewer", token)' in page  # through the signed-in proxy
    assert not [name for name in CONTROLLER_NAMES if name in page.lower()]


def test_viewer_port_comes_from_the_lookup(app, client: TestClient, study_session) -> None:  # type: ignore[no-untyped-def]
    _auth, session = study_session
    url = f"/participant/{session['participant_token']}/viewer"
    assert client.get(url).json() == {"port": None}  # nothing wired: waiting for the experimenter
    set_viewer_lookup(app, lambda session_id: 43210 if session_id == session["id"] else None)
    assert client.get(url).json() == {"port": 43210}
    set_viewer_lookup(app, lambda _session_id: None)
    assert client.get(url).json() == {"port": None}
