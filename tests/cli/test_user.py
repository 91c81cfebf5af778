"""`neckstudy user create`: password from NECKSTUDY_PASSWORD or typed twice; clear refusals."""

from __future__ import annotations

import pytest

from app.db.accounts import authenticate
from app.db.engine import make_engine, make_session_factory
from tests.utils.cli import invoke

PASSWORD = "a long enough secret"


def signs_in(url: str, username: str, password: str) -> bool | None:
    """None if the account does not exist or the password is wrong, else whether it is an admin."""
    engine = make_engine(url)
    try:
        with make_session_factory(engine)() as session:
            user = authenticate(session, username=username, password=password)
            return None if user is None else user.is_admin
    finally:
        engine.dispose()


def test_the_password_comes_from_the_environment(empty_url: str) -> None:
    result = invoke(
        ["user", "create", "carol", "--admin"], database_url=empty_url, NECKSTUDY_PASSWORD=PASSWORD
    )
    assert result.exit_code == 0, result.output
    assert "created experimenter carol (admin)" in result.output
    assert signs_in(empty_url, "carol", PASSWORD) is True, "migrated on the way, admin, argon2 password"
    assert signs_in(empty_url, "carol", "wrong password") is None


def test_the_password_is_typed_twice(empty_url: str) -> None:
    typed = f"{PASSWORD}\nsomething else\n{PASSWORD}\n{PASSWORD}\n"  # a mismatch, then a match
    result = invoke(["user", "create", "dave"], database_url=empty_url, input=typed)
    assert result.exit_code == 0, result.output
    assert "do not match" in result.output
    assert PASSWORD not in result.output, "the prompt hides what is typed"
    assert signs_in(empty_url, "dave", PASSWORD) is False


@pytest.mark.parametrize(
    ("username", "password", "message"),
    [
        ("erin", "short", "at least 8 characters"),
        ("bad name", PASSWORD, "must be 1-64 letters"),
        ("x" * 65, PASSWORD, "must be 1-64 letters"),
    ],
)
def test_bad_accounts_are_refused_with_a_message(
    empty_url: str, username: str, password: str, message: str
) -> None:
    result = invoke(["user", "create", username], database_url=empty_url, NECKSTUDY_PASSWORD=password)
    assert result.exit_code == 2 and message in result.output, result.output


def test_an_existing_username_is_refused(empty_url: str) -> None:
    assert (
        invoke(["user", "create", "frank"], database_url=empty_url, NECKSTUDY_PASSWORD=PASSWORD).exit_code
        == 0
    )
    result = invoke(["user", "create", "frank"], database_url=empty_url, NECKSTUDY_PASSWORD="another secret!")
    assert result.exit_code == 2 and "exists" in result.output
    assert signs_in(empty_url, "frank", PASSWORD) is False, "the first account is untouched"
