"""Every scene's viser server listens on loopback only, whatever NECKSTUDY_HOST says: its port takes
no sign-in, so nothing off this machine may reach it (browsers go through the proxy routes)."""

from __future__ import annotations

import socket

import pytest
from fastapi.testclient import TestClient

from app.api.main import create_app
from app.brace.kinematics import load_geometry
from app.config import Settings
from app.tasks.symbol_wall import wall_layout
from app.viewer.brace_scene import BraceScene
from app.viewer.experimenter import ExperimenterScene
from app.viewer.participant import ParticipantScene
from tests.utils.study import (
    API,
    create_study,
    login,
    make_experimenter,
    new_session,
    register,
    start_session,
)


def _lan_address() -> str | None:
    """This machine's address on its default route (a UDP "connect" sends nothing), None without one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: only picks the outgoing interface
        except OSError:
            return None
        address = s.getsockname()[0]
    return None if address.startswith("127.") else address


def _assert_loopback_only(port: int) -> None:
    with socket.create_connection(("127.0.0.1", port), timeout=5):
        pass  # this machine reaches it
    lan = _lan_address()
    if lan is not None:
        with pytest.raises(ConnectionRefusedError), socket.create_connection((lan, port), timeout=5):
            pass


def test_each_scene_binds_loopback() -> None:
    scenes = [
        ParticipantScene.create(),
        ExperimenterScene.create(),
        BraceScene.create(load_geometry(), wall_layout(0), on_estop=lambda: None, on_found=lambda: None),
    ]
    try:
        for scene in scenes:
            assert scene.server.get_host() == "127.0.0.1"
            _assert_loopback_only(scene.port)
    finally:
        for scene in scenes:
            scene.close()


@pytest.mark.parametrize("migrated_url", ["sqlite"], indirect=True)
def test_a_live_sessions_viewers_ignore_neckstudy_host(db_url, tmp_path) -> None:  # type: ignore[no-untyped-def]
    # The HTTP server would bind all interfaces (TestClient binds none); the scenes still bind loopback.
    settings = Settings(DATABASE_URL=db_url, DATA_DIR=tmp_path / "data", HOST="0.0.0.0")
    make_experimenter(db_url)
    with TestClient(create_app(settings)) as client:
        auth = login(client)
        vr = new_session(client, auth)
        exo = start_session(
            client, auth, create_study(client, auth, "exo_symbol_wall", "exo")["id"], register(client, auth)
        )
        ports = []
        for session, source in ((vr, "simulated"), (exo, "simulated_wall")):
            r = client.post(f"{API}/sessions/{session['id']}/live", json={"source": source}, headers=auth)
            assert r.status_code == 200, r.text
            ports += [p for key, p in r.json().items() if key.endswith("_viewer_port") and p is not None]
        assert len(ports) == 3  # VR: participant and experimenter; exo: the brace view
        for port in ports:
            _assert_loopback_only(port)
