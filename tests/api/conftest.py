"""API fixtures: signed-in experimenters and a real server process."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from argon2 import PasswordHasher
from fastapi.testclient import TestClient

from app.db import accounts
from tests.utils.server import LiveServer
from tests.utils.study import Auth, login, make_experimenter


@pytest.fixture(autouse=True)
def cheap_password_hashes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Argon2 at its lowest cost in this process: sign-ins are not what these tests measure."""
    monkeypatch.setattr(accounts, "_hasher", PasswordHasher(time_cost=1, memory_cost=8, parallelism=1))


@pytest.fixture
def auth(client: TestClient, db_url: str) -> Auth:
    """Bearer header of `alice`, an experimenter without admin rights."""
    make_experimenter(db_url, "alice")
    return login(client, "alice")


@pytest.fixture
def admin_auth(client: TestClient, db_url: str) -> Auth:
    """Bearer header of `root`, an admin (may read demographics)."""
    make_experimenter(db_url, "root", admin=True)
    return login(client, "root")


@pytest.fixture(scope="module")
def live_server(module_db_url: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """The app served by two uvicorn worker processes, shared by a module's tests; `alice` signs in.

    Two processes as a lab server may run: what serializes concurrent changes must be the
    database's locks. The tests that share it keep to their own studies (one start serves all).
    """
    make_experimenter(module_db_url, "alice", admin=True)
    data_dir = tmp_path_factory.mktemp("server-data")
    server = LiveServer(module_db_url, data_dir, workers=2)
    server.start()
    try:
        yield server
    finally:
        server.stop()
