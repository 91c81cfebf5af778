"""A dashboard tab in Chromium, driven the way an experimenter drives it, that keeps every console
error, screenshots each page and records each page load's navigation timing."""

from __future__ import annotations

import json
import re
import statistics
from dataclasses import dataclass, field
from typing import Any

import httpx

from tests.utils.server import LiveServer
from tests.viewer.browser import ARTIFACTS as ALL_ARTIFACTS

ARTIFACTS = ALL_ARTIFACTS / "dashboard"
LAPTOP = {"width": 1280, "height": 800}
TABLET = {"width": 820, "height": 1180}  # a 10.9" tablet, portrait
WAIT_MS = 90_000  # generous: software rendering on a machine shared with other jobs

# Chromium logs every refused fetch as a console error. The runner asks whether a gaze source is
# attached, and the API answers 404 while none is: that refusal is the answer, not a fault.
EXPECTED_REFUSALS = [(404, re.compile(r"/api/v1/sessions/\d+/live$"))]
_REFUSED = re.compile(r"^Failed to load resource: the server responded with a status of (\d+)")

# The page's navigation timing, and when it first showed its data (`pageReady()` in static/js/api.js).
TIMING_JS = """() => {
  const n = performance.getEntriesByType('navigation')[0];
  return { ttfb: n.responseStart, dom_content_loaded: n.domContentLoadedEventEnd, load: n.loadEventEnd,
           ready: window.__readyAt ?? null };
}"""
READY = "body[data-ready]"

TIMINGS: list[dict[str, Any]] = []


def clear_timings() -> None:
    TIMINGS.clear()
    for name in ("page-timings.json", "page-timings.md"):
        (ARTIFACTS / name).unlink(missing_ok=True)


def write_timings() -> None:
    """All loads as JSON, and per page and viewport the median and worst load as a Markdown table."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "page-timings.json").write_text(json.dumps(TIMINGS, indent=1))
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for t in TIMINGS:
        groups.setdefault((t["page"], t["viewport"]), []).append(t)
    lines = [
        "| page | viewport | loads | TTFB | DOMContentLoaded | load | data shown (median / max) |",
        "|---|---|---|---|---|---|---|",
    ]
    for (page, viewport), loads in groups.items():

        def med(key: str, loads: list[dict[str, Any]] = loads) -> str:
            values = [t[key] for t in loads if t[key] is not None]
            return f"{statistics.median(values):.0f}" if values else "-"

        worst = max((t["ready"] for t in loads if t["ready"] is not None), default=None)
        worst_text = "-" if worst is None else f"{worst:.0f}"
        lines.append(
            f"| {page} | {viewport} | {len(loads)} | {med('ttfb')} | {med('dom_content_loaded')} "
            f"| {med('load')} | {med('ready')} / {worst_text} |"
        )
    (ARTIFACTS / "page-timings.md").write_text("\n".join(lines) + "\n")


@dataclass
class Dashboard:
    """One browser context (its own sessionStorage) with a main tab and any tabs opened beside it."""

    context: Any
    page: Any
    server: LiveServer
    name: str
    viewport: str
    errors: list[str] = field(default_factory=list)
    refusals: list[tuple[int, re.Pattern[str]]] = field(default_factory=lambda: list(EXPECTED_REFUSALS))

    @classmethod
    def open(
        cls,
        browser: Any,
        server: LiveServer,
        *,
        name: str,
        viewport: dict[str, int] = LAPTOP,
        touch: bool = False,
    ) -> Dashboard:
        context = browser.new_context(viewport=viewport, has_touch=touch, accept_downloads=True)
        context.set_default_timeout(WAIT_MS)
        board = cls(context, context.new_page(), server, name, f"{viewport['width']}x{viewport['height']}")
        board.watch(board.page)
        return board

    @property
    def base(self) -> str:
        return self.server.base_url

    # Console ---------------------------------------------------------------------------------
    def watch(self, page: Any) -> None:
        page.on("console", lambda message: self._console(message))
        page.on("pageerror", lambda error: self.errors.append(f"uncaught: {error}"))

    def _console(self, message: Any) -> None:
        if message.type != "error":
            return
        url = message.location.get("url", "")
        refused = _REFUSED.match(message.text)
        if refused and any(int(refused[1]) == code and p.search(url) for code, p in self.refusals):
            return
        self.errors.append(f"{message.text} ({url})")

    def expect_refusal(self, status: int, url_pattern: str) -> None:
        """A request the test makes the page send knowing the API refuses it (its console line is fine)."""
        self.refusals.append((status, re.compile(url_pattern)))

    def close(self) -> list[str]:
        self.context.close()
        return self.errors

    # Pages -----------------------------------------------------------------------------------
    def goto(self, path: str, page: Any = None) -> Any:
        """Open a dashboard page and wait until it shows its data; its load timing is recorded."""
        page = page or self.page
        page.goto(self.base + path)
        self.wait_ready(page)
        self.record(page, path.split("?")[0])
        return page

    def wait_ready(self, page: Any = None) -> None:
        (page or self.page).wait_for_selector(READY, state="attached")

    def record(self, page: Any, label: str) -> None:
        TIMINGS.append(
            {"page": label, "viewport": self.viewport, "test": self.name, **page.evaluate(TIMING_JS)}
        )
        write_timings()

    def shot(self, name: str, page: Any = None, *, full_page: bool = False) -> None:
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        (page or self.page).screenshot(
            path=str(ARTIFACTS / f"{name}-{self.viewport}.png"), full_page=full_page
        )

    def sign_in(self) -> None:
        """The sign-in form, as the first user: `admin` with the password `neckstudy serve` printed."""
        page = self.page
        page.goto(f"{self.base}/signin")
        self.wait_ready()
        self.record(page, "/signin")
        page.fill("#username", "admin")
        page.fill("#password", self.server.admin_password)
        page.click("#signin-submit")
        page.wait_for_url(f"{self.base}/")
        self.wait_ready()

    def new_tab(self, path: str) -> Any:
        """Another tab of the same sign-in (as a link opened in a new tab carries it along)."""
        storage = self.page.evaluate("() => JSON.stringify(Object.assign({}, sessionStorage))")
        tab = self.context.new_page()
        self.watch(tab)
        tab.goto(f"{self.base}/static/favicon.svg")  # same origin, so the storage can be set
        tab.evaluate(
            "(s) => { for (const [k, v] of Object.entries(JSON.parse(s))) sessionStorage.setItem(k, v); }",
            storage,
        )
        return self.goto(path, tab)

    # The API, with the tab's own token -------------------------------------------------------
    @property
    def token(self) -> str:
        return self.page.evaluate("() => sessionStorage.getItem('neckstudy.token')")

    def api(self) -> httpx.Client:
        return httpx.Client(
            base_url=f"{self.base}/api/v1", headers={"Authorization": f"Bearer {self.token}"}, timeout=30
        )
