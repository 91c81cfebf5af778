"""`neckstudy serve`'s start-up: the first admin account, and a clear exit on a broken protocol folder."""

from __future__ import annotations

import stat
from pathlib import Path

from app.config import Settings
from app.db.accounts import authenticate
from app.db.engine import make_engine, make_session_factory
from app.db.migrate import upgrade
from tests.utils.cli import invoke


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
