"""Dashboard browser-test fixtures: one `neckstudy serve` for the package, Debian's Chromium, and
signed-in dashboard tabs that fail their test on any browser console error.

The server is what a lab starts (migrations, the first `admin` account with its one-time password,
uvicorn) on a fresh SQLite file; the tests sign in with that password through the sign-in page.
Screenshots and the page-load timings go to test-artifacts/dashboard/ (git-ignored); the timings
are also printed at the end of the run.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.api.browser.dashboard import ARTIFACTS, TIMINGS, Dashboard, clear_timings
from tests.utils.server import LiveServer


@pytest.fixture(scope="package")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    clear_timings()
    data_dir = tmp_path_factory.mktemp("dashboard-server")
    live = LiveServer(f"sqlite:///{data_dir / 'neckstudy.db'}", data_dir, neckstudy=True)
    live.start(timeout=120)
    try:
        yield live
    finally:
        live.stop()


@pytest.fixture
def tab(browser: Any, server: LiveServer, request: pytest.FixtureRequest) -> Iterator[Dashboard]:
    """A laptop-sized (1280x800) tab, not signed in; the test fails on any console error in it."""
    board = Dashboard.open(browser, server, name=request.node.name)
    try:
        yield board
    finally:
        errors = board.close()
    assert not errors, "browser console errors:\n" + "\n".join(errors)


@pytest.fixture
def dashboard(tab: Dashboard) -> Dashboard:
    """The tab, signed in as `admin` through the sign-in page."""
    tab.sign_in()
    return tab


def pytest_terminal_summary(terminalreporter: Any) -> None:
    path: Path = ARTIFACTS / "page-timings.md"
    if TIMINGS and path.is_file():  # pages were loaded in this run
        terminalreporter.section("dashboard page-load timings (navigation timing, ms)")
        terminalreporter.write(path.read_text())
