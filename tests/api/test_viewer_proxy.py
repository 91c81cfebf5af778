"""The live views through the server's own port, signed in (app/api/viewer_proxy.py).

A real uvicorn serves the app; raw viser clients (real websockets, viser's subprotocol) connect to
the proxy routes as the browser's viser client does. Through them a live session's experimenter
scene arrives and its Start and Stop work; without a valid token of the right kind nothing is
relayed, and the refusal says why in the close code and reason; a viewer that goes away closes the
browser's side cleanly.
"""

from __future__ import annotations

import logging
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import httpx
import pytest
import viser
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect
from websockets.typing import Subprotocol

from app.api.main import create_app
from tests.utils.study import API, create_study, login, make_experimenter, register, start_session
from tests.viewer.browser import serve
from tests.viewer.wire import RawClient, click, gui_by_label, wait_for

VISER = Subprotocol(f"viser-v{viser.__version__}")
PROTOCOL = """
name: proxy_{suffix}
title: The live views through the proxy
version: 1
layer: vr
controllers: [quadrant, vector]
tasks:
  - {{name: linear_pursuit, familiarization_s: 600, trial_s: 0.5}}
comparison: {{scheme: knockout, allow_no_preference: true, tie_policy: random_advance}}
scoring: {{source: task_engine, normalization: none, average_repeats: true}}
randomization: {{seed: 3}}
"""


@dataclass
class Lab:
    """The app on a real port: its HTTP client, alice's bearer header and token."""

    app: Any
    base: str
    http: httpx.Client
    auth: dict[str, str]

    @property
    def token(self) -> str:
        return self.auth["Authorization"].removeprefix("Bearer ")

    def ws(self, path: str, token: str | None = None) -> str:
        query = "" if token is None else f"?token={token}"
        return f"{self.base.replace('http://', 'ws://')}{API}{path}{query}"

    def session(self, *, live: bool = True) -> dict[str, Any]:
        """A fresh VR session (familiarization long enough never to end here), live on a simulated
        participant unless `live` is False."""
        r = self.http.post(
            f"{API}/studies",
            json={"name": f"proxy-{uuid.uuid4().hex[:6]}", "protocol_yaml": PROTOCOL.format(suffix="vr")},
            headers=self.auth,
        )
        assert r.status_code == 201, r.text
        session = start_session(self.http, self.auth, r.json()["id"], register(self.http, self.auth))
        if live:
            r = self.http.post(
                f"{API}/sessions/{session['id']}/live", json={"source": "simulated"}, headers=self.auth
            )
            assert r.status_code == 200, r.text
        return session

    def running(self, session_id: int) -> int | None:
        r = self.http.get(f"{API}/sessions/{session_id}/live", headers=self.auth)
        assert r.status_code == 200, r.text
        return r.json()["running_trial"]

    def scenes(self, session_id: int) -> dict[str, viser.ViserServer]:
        """The session's viser servers by role (the runtime closes each scene: found among its
        close callbacks, by the port the live status names)."""
        runtime = self.app.state.runtimes.get(session_id)
        servers = {
            cb.__self__.server.get_port(): cb.__self__.server
            for cb in runtime.on_close
            if isinstance(getattr(getattr(cb, "__self__", None), "server", None), viser.ViserServer)
        }
        return {role: servers[port] for role, port in self.app.state.viewer_ports[session_id].items()}


@pytest.fixture
def lab(settings, db_url) -> Iterator[Lab]:  # type: ignore[no-untyped-def]
    make_experimenter(db_url, "alice")
    app = create_app(settings)
    with serve(app) as base, httpx.Client(base_url=base, timeout=30) as http:
        yield Lab(app, base, http, login(http, "alice"))


@pytest.fixture
def server_problems() -> Iterator[list[logging.LogRecord]]:
    """Warnings and errors the server logs meanwhile (uvicorn's logger does not propagate to the root)."""
    records: list[logging.LogRecord] = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = records.append  # type: ignore[method-assign]
    loggers = [logging.getLogger(name) for name in ("uvicorn.error", "app", "websockets")]
    for logger in loggers:
        logger.addHandler(handler)
    try:
        yield records
    finally:
        for logger in loggers:
            logger.removeHandler(handler)


def refusal(url: str) -> tuple[int | None, str | None]:
    """Open `url` as viser's client does: the close code and reason, asserting nothing came first."""
    with connect(url, subprotocols=[VISER], proxy=None, open_timeout=10) as ws:
        assert ws.subprotocol == VISER, "a refusal still selects the offered subprotocol (Chrome needs it)"
        try:
            message = ws.recv(timeout=10)
        except ConnectionClosed:
            return ws.close_code, ws.close_reason
    raise AssertionError(f"{url} relayed a message of {len(message)} bytes")


@pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)  # the relay, not the database
def test_the_experimenter_scene_arrives_through_the_proxy_and_its_buttons_work(lab: Lab) -> None:
    session = lab.session()
    sid = session["id"]
    first = session["next"]["trial"]
    scene = lab.scenes(sid)["experimenter"]
    with RawClient(url=lab.ws(f"/sessions/{sid}/viewer", lab.token)) as viewer:
        assert viewer._ws is not None and viewer._ws.subprotocol == VISER  # viser's choice, relayed
        wait_for(lambda: gui_by_label(viewer, "Start") is not None, what="the buttons through the proxy")
        wait_for(lambda: len(scene.get_clients()) == 1, what="the relay as the scene's one client")
        # The experimenter scene's own nodes: the floor, the task cubes, the head frame.
        assert {"GridMessage", "BatchedMeshesMessage", "FrameMessage"} <= viewer.types()

        click(viewer, "Start")  # the browser's message reaches viser through the proxy
        wait_for(lambda: lab.running(sid) == first["id"], what="Start through the proxy to run the trial")
        wait_for(lambda: not gui_by_label(viewer, "Stop")["disabled"], what="Stop enabled")
        before = len(viewer.received)
        time.sleep(1.0)
        assert len(viewer.received) - before >= 10, "the running trial's frames are relayed"
        click(viewer, "Stop")
        wait_for(lambda: lab.running(sid) is None, what="Stop through the proxy to stop the trial")
    wait_for(lambda: not scene.get_clients(), what="the relay to leave viser when the client leaves")
    rows = lab.http.get(f"{API}/studies/{session['study_id']}/export/trials", headers=lab.auth).json()
    stopped = next(row for row in rows if row["trial_id"] == first["id"])
    assert stopped["status"] == "aborted" and stopped["abort_reason"] == "stopped by the experimenter"


@pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)
def test_viser_still_checks_the_client_version_through_the_proxy(lab: Lab) -> None:
    sid = lab.session()["id"]
    url = lab.ws(f"/sessions/{sid}/viewer", lab.token)
    with connect(url, subprotocols=[Subprotocol("viser-v0.0.1")], proxy=None) as ws:
        with pytest.raises(ConnectionClosed):
            ws.recv(timeout=10)
    assert ws.close_code == 1002 and "Version mismatch" in (ws.close_reason or "")


def test_no_token_of_the_right_kind_gets_anything_relayed(lab: Lab) -> None:
    session = lab.session()
    sid = session["id"]
    participant = session["participant_token"]
    revoked = login(lab.http, "alice")["Authorization"].removeprefix("Bearer ")
    assert (
        lab.http.post(f"{API}/auth/logout", headers={"Authorization": f"Bearer {revoked}"}).status_code == 204
    )
    experimenter = f"/sessions/{sid}/viewer"
    cases = {
        "no token": (lab.ws(experimenter), 4401, "sign in: send ?token=<token>"),
        "a bad token": (lab.ws(experimenter, "not-a-token"), 4401, "invalid or expired token"),
        "a revoked token": (lab.ws(experimenter, revoked), 4401, "invalid or expired token"),
        "a participant token": (
            lab.ws(experimenter, participant),
            4403,
            "a participant token cannot use experimenter endpoints",
        ),
        "participant view, no token": (
            lab.ws("/participant/viewer"),
            4401,
            "send the session's participant token",
        ),
        "participant view, an experimenter's token": (
            lab.ws("/participant/viewer", lab.token),
            4401,
            "unknown participant token",
        ),
    }
    for case, (url, code, reason) in cases.items():
        assert refusal(url) == (code, reason), case
    assert lab.http.get(f"{API}/auth/me", headers=lab.auth).status_code == 200  # only that token was revoked
    assert not any(server.get_clients() for server in lab.scenes(sid).values()), "nothing reached viser"
    assert lab.running(sid) is None

    # A session without a live viewer says so (a known token, the viewer simply is not there).
    idle = lab.session(live=False)
    assert refusal(lab.ws(f"/sessions/{idle['id']}/viewer", lab.token)) == (
        4404,
        f"no live viewer for session {idle['id']}",
    )
    assert refusal(lab.ws("/participant/viewer", idle["participant_token"])) == (
        4404,
        f"no live viewer for session {idle['id']}",
    )


@pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)
def test_a_participant_token_reaches_its_own_sessions_participant_scene_only(lab: Lab) -> None:
    own, other = lab.session(), lab.session(live=False)
    scenes = lab.scenes(own["id"])
    with RawClient(url=lab.ws("/participant/viewer", own["participant_token"])) as viewer:
        wait_for(lambda: len(scenes["participant"].get_clients()) == 1, what="the participant scene's client")
        wait_for(lambda: "ReplayDoneMessage" in viewer.types(), what="the participant scene's replay")
        assert not scenes["experimenter"].get_clients()
        assert "GuiButtonMessage" not in viewer.types()  # no Start, no Stop: not the experimenter's scene
    # The other session's token is not the first session's: its own session has no viewer.
    assert refusal(lab.ws("/participant/viewer", other["participant_token"])) == (
        4404,
        f"no live viewer for session {other['id']}",
    )
    assert refusal(lab.ws(f"/sessions/{own['id']}/viewer", own["participant_token"]))[0] == 4403


@pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)
def test_an_exo_sessions_experimenter_view_is_the_brace_scene(lab: Lab) -> None:
    study = create_study(lab.http, lab.auth, "exo_symbol_wall", name=f"exo-{uuid.uuid4().hex[:6]}")
    session = start_session(lab.http, lab.auth, study["id"], register(lab.http, lab.auth))
    sid = session["id"]
    r = lab.http.post(f"{API}/sessions/{sid}/live", json={"source": "simulated_wall"}, headers=lab.auth)
    assert r.status_code == 200, r.text
    with RawClient(url=lab.ws(f"/sessions/{sid}/viewer", lab.token)) as viewer:
        wait_for(lambda: gui_by_label(viewer, "EMERGENCY STOP") is not None, what="the brace view's panel")
    assert refusal(lab.ws("/participant/viewer", session["participant_token"])) == (
        4404,
        f"no live viewer for session {sid}",  # the participant wears the brace: no participant scene
    )


@pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)
def test_a_viewer_that_goes_away_closes_the_browser_side_cleanly(
    lab: Lab, server_problems: list[logging.LogRecord]
) -> None:
    sid = lab.session()["id"]
    url = lab.ws(f"/sessions/{sid}/viewer", lab.token)
    with RawClient(url=url) as viewer:
        wait_for(lambda: gui_by_label(viewer, "Start") is not None, what="the buttons")
        assert lab.http.delete(f"{API}/sessions/{sid}/live", headers=lab.auth).status_code == 204
        assert viewer._thread is not None
        viewer._thread.join(timeout=10)  # the receiving thread ends with the connection
        assert not viewer._thread.is_alive(), "the relay closed the client's side"
        assert viewer._ws is not None
        assert (viewer._ws.close_code, viewer._ws.close_reason) == (1001, "the viewer closed")
    assert refusal(url) == (4404, f"no live viewer for session {sid}")  # viser's client retries: told why
    # A new source's scene is reached at the same URL.
    r = lab.http.post(f"{API}/sessions/{sid}/live", json={"source": "simulated"}, headers=lab.auth)
    assert r.status_code == 200, r.text
    with RawClient(url=url) as viewer:
        wait_for(lambda: gui_by_label(viewer, "Start") is not None, what="the new scene's buttons")
    assert server_problems == []
