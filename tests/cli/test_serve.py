"""`neckstudy serve`'s start-up: the first admin account, and a clear exit on a broken protocol folder."""

from __future__ import annotations

import stat
from contextlib import suppress
from pathlib import Path

import httpx
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from app.cli.logs import redact
from app.config import Settings
from app.db.accounts import authenticate
from app.db.engine import make_engine, make_session_factory
from app.db.migrate import upgrade
from tests.utils.cli import invoke
from tests.utils.server import LiveServer
from tests.utils.study import API


def test_an_empty_database_gets_an_admin_whose_password_is_in_a_private_file(
    empty_url: str, tmp_path: Path
) -> None:
    from app.cli.serve import ensure_first_account

    upgrade(empty_url)
    settings = Settings(DATABASE_URL=empty_url, DATA_DIR=tmp_path / "data")
    password = ensure_first_account(settings)
    assert password is not None
    path = settings.DATA_DIR / "initial-admin-password.txt"
    assert path.read_text().strip() == password
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    engine = make_engine(empty_url)
    with make_session_factory(engine)() as session:
        user = authenticate(session, username="admin", password=password)
        assert user is not None and user.is_admin
    engine.dispose()
    # A second start changes nothing.
    assert ensure_first_account(settings) is None
    assert path.read_text().strip() == password


def test_a_broken_protocol_folder_stops_the_server_with_a_message(empty_url: str, tmp_path: Path) -> None:
    protocols = tmp_path / "protocols"
    protocols.mkdir()
    (protocols / "bad.yaml").write_text("name: bad\nlayer: vr\ncontrollers: [a]\n")
    result = invoke(
        ["serve", "--port", "1"],
        database_url=empty_url,
        NECKSTUDY_PROTOCOLS_DIR=str(protocols),
        NECKSTUDY_DATA_DIR=str(tmp_path / "data"),
    )
    assert result.exit_code == 2, result.output
    assert "bad.yaml" in result.output and "controllers" in result.output


def test_the_server_log_never_shows_a_token(tmp_path: Path) -> None:
    """The views' and the stream's WebSockets carry their token in the URL; uvicorn logs each path."""
    server = LiveServer(f"sqlite:///{tmp_path / 'lab.db'}", tmp_path, neckstudy=True)
    server.start()
    try:
        with httpx.Client(base_url=server.base_url, timeout=30) as http:
            r = http.post(f"{API}/auth/token", json={"username": "admin", "password": server.admin_password})
            token = r.json()["access_token"]
            ws = server.base_url.replace("http://", "ws://") + API
            for path in (f"/sessions/1/viewer?token={token}", f"/sessions/1/stream?token={token}&x=1"):
                with suppress(InvalidStatus, ConnectionClosed), connect(ws + path, proxy=None) as sock:
                    sock.recv(timeout=10)  # refused either way: no such session
            assert http.get(f"{API}/health", params={"token": token}).status_code == 200
    finally:
        server.stop()
    log = server.log()
    assert "/sessions/1/viewer?token=<hidden>" in log and "/stream?token=<hidden>&x=1" in log, log
    assert "/health?token=<hidden>" in log, log
    assert token not in log


def test_redact_hides_every_token_parameter_and_nothing_else() -> None:
    assert redact("GET /a?token=abc&x=1 HTTP/1.1") == "GET /a?token=<hidden>&x=1 HTTP/1.1"
    assert redact("/a?x=1&access_token=abc") == "/a?x=1&access_token=<hidden>"
    assert redact("/a?mytoken=abc&TOKEN=d") == "/a?mytoken=abc&TOKEN=<hidden>"
    assert redact("no query here: token is a word") == "no query here: token is a word"
