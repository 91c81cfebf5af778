"""Driving the session runner page with clicks and keys only, as an experimenter does."""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlparse

from app.config import PROJECT_ROOT
from tests.api.browser.dashboard import ARTIFACTS, Dashboard
from tests.viewer.browser import CONNECTED_JS

STEP_JS = "() => document.body.dataset.step"
# The runner waits for the experimenter: a trial to start, an answer to give, or nothing left to do.
WAITING_JS = """() => !document.body.dataset.busy &&
  /(^trial:\\d+:pending$|^answer:|^finished)/.test(document.body.dataset.step || '')"""
# A new source's view: its URL (through the proxy) is the old one's, the scene's port is new.
NEW_VIEWER_JS = """(before) => {
  const viewer = document.querySelector('#viewer');
  return !viewer.hidden && viewer.dataset.view && viewer.dataset.view !== before;
}"""


def query_id(page: Any, name: str) -> int:
    return int(parse_qs(urlparse(page.url).query)[name][0])


def short_protocol(bundled: str, *, trial_s: float, familiarization_s: float) -> str:
    """A bundled protocol's YAML with shorter trials: the same tasks, pool, knockout and seed."""
    text = (PROJECT_ROOT / "study_protocols" / f"{bundled}.yaml").read_text()
    text = re.sub(r"^name: \S+", f"name: {bundled}_short", text, count=1, flags=re.M)
    text = re.sub(r"trial_s: [\d.]+", f"trial_s: {trial_s:g}", text)
    return re.sub(r"familiarization_s: [\d.]+", f"familiarization_s: {familiarization_s:g}", text)


def create_study(board: Dashboard, name: str, *, protocol: str | None = None, yaml: str | None = None) -> int:
    """The studies page: a study from a bundled protocol or from YAML typed in; returns its id."""
    page = board.goto("/studies")
    page.select_option("#study-protocol", protocol or "__yaml__")
    if yaml is not None:
        page.fill("#study-yaml", yaml)
    page.fill("#study-name", name)
    page.click("#create-submit")
    page.wait_for_selector("#study-detail:not([hidden])")
    return query_id(page, "id")


def register_and_start(board: Dashboard, study_id: int, **demographics: str) -> tuple[str, int]:
    """The participants page, then its "start a session" link into the runner; (code, session id)."""
    page = board.goto("/participants")
    for field_id, value in demographics.items():
        page.fill(f"#{field_id}", value)
    page.check("#consent")
    page.click("#register-submit")
    code = page.locator("#new-code").text_content()
    page.click("#registered a")
    board.wait_ready()
    assert page.locator("#new-participant").input_value() == code
    page.select_option("#new-study", str(study_id))
    page.click("#new-session-submit")
    page.wait_for_url("**/runner?session=*")
    board.wait_ready()
    board.record(page, "/runner")
    return code, query_id(page, "session")


def attach(page: Any, source: str, *, speed: float, lead_in: float = 0) -> None:
    """The gaze-source form; waits until the live view of the new source is connected."""
    page.fill("#lead-in", f"{lead_in:g}")
    page.select_option("#source", source)
    page.fill("#speed", f"{speed:g}")
    before = page.locator("#viewer").get_attribute("data-view")
    page.click("#attach")
    page.locator(".message.ok", has_text="Gaze source attached").last.wait_for()
    page.wait_for_function(NEW_VIEWER_JS, arg=before or "")
    live_view(page)


def _websocket_of(viewer_url: str) -> str | None:
    """The `websocket` parameter of a /viewer/ URL (viser rewrites it unescaped: both read the same)."""
    return parse_qs(urlparse(viewer_url).query).get("websocket", [None])[0]


def live_view(page: Any) -> Any:
    """The embedded experimenter view, connected to its viser server through the page's own server
    (signed in: the session's proxy route, never a scene's raw port)."""
    viewer = page.locator("#viewer")
    socket = _websocket_of(viewer.get_attribute("src"))
    assert socket is not None
    parts = urlparse(socket)
    assert parts.netloc == urlparse(page.url).netloc, socket
    assert re.fullmatch(r"/api/v1/sessions/\d+/viewer", parts.path), socket
    assert parts.query.startswith("token="), socket
    frame = viewer.element_handle().content_frame()
    frame.wait_for_url(lambda url: _websocket_of(url) == socket)
    frame.wait_for_function(CONNECTED_JS, polling=100)
    return frame


def step(page: Any) -> str:
    return page.evaluate(STEP_JS)


def press_and_wait(page: Any, key: str) -> str:
    """Press a key and wait until the step changes; returns the new step."""
    before = step(page)
    page.keyboard.press(key)
    page.wait_for_function("(before) => document.body.dataset.step !== before", arg=before)
    return step(page)


@dataclass
class Drive:
    """Runs a session to its end from the keyboard: Enter starts each trial, answers cycle."""

    page: Any
    answers: list[str] = field(default_factory=lambda: ["1", "2", "0"])
    trials: int = 0
    answered: int = 0

    def until_finished(self, on_answer: Any = None) -> None:
        while True:
            self.page.wait_for_function(WAITING_JS)
            now = step(self.page)
            if now.startswith("finished"):
                return
            if now.startswith("answer"):
                if on_answer is not None and on_answer(self):
                    continue
                press_and_wait(self.page, self.answers[self.answered % len(self.answers)])
                self.answered += 1
            else:
                press_and_wait(self.page, "Enter")
                self.trials += 1


def download_csv(board: Dashboard, page: Any, export: str) -> list[dict[str, str]]:
    """Click an export button; the downloaded file is kept among the artifacts and parsed."""
    with page.expect_download() as info:
        page.click(f"[data-export='{export}']")
    download = info.value
    path: Path = ARTIFACTS / download.suggested_filename
    download.save_as(path)
    with path.open(newline="") as f:
        return list(csv.DictReader(f))
