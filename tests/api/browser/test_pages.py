"""The dashboard's pages in Chromium: sign-in and sign-out, every page at laptop and tablet size, studies
from a bundled protocol with their snapshot, participants with demographics and consent, the funnel."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from app.config import PROJECT_ROOT
from tests.api.browser.dashboard import LAPTOP, TABLET, Dashboard
from tests.utils.server import LiveServer

PAGES = ["/", "/studies", "/participants", "/runner", "/results", "/funnel"]
TOUCH_PX = 44
# Everything a finger may press, as shown (hidden ones have no box).
TARGETS_JS = """() => [...document.querySelectorAll(
    'button, select, input:not([type=checkbox]), textarea, nav a, a.button, td a, p a, summary')]
  .filter((e) => e.getClientRects().length && getComputedStyle(e).visibility !== 'hidden'
                 && !e.closest('.message'))
  .map((e) => ({ what: e.outerHTML.slice(0, 80), height: e.getBoundingClientRect().height }))"""
OVERFLOW_JS = "() => document.documentElement.scrollWidth - document.documentElement.clientWidth"
# The bundled VR protocol with a negative trial duration in its first task.
BAD_PROTOCOL = (
    (PROJECT_ROOT / "study_protocols" / "vr_four_tasks.yaml")
    .read_text()
    .replace("trial_s: 30", "trial_s: -1", 1)
)


@pytest.fixture(params=[LAPTOP, TABLET], ids=["laptop", "tablet"])
def sized(browser: Any, server: LiveServer, request: pytest.FixtureRequest) -> Iterator[Dashboard]:
    """A signed-in tab at each viewport (the tablet one with touch)."""
    board = Dashboard.open(
        browser, server, name=request.node.name, viewport=request.param, touch=request.param is TABLET
    )
    try:
        board.sign_in()
        yield board
    finally:
        errors = board.close()
    assert not errors, "browser console errors:\n" + "\n".join(errors)


def test_sign_in_shows_the_api_reason_then_signs_in_and_out(tab: Dashboard) -> None:
    page = tab.page
    page.goto(f"{tab.base}/studies")
    page.wait_for_url(f"{tab.base}/signin?next=%2Fstudies")  # not signed in: sent to sign in first
    tab.wait_ready()
    tab.shot("signin")

    tab.expect_refusal(401, r"/api/v1/auth/token$")
    page.fill("#username", "admin")
    page.fill("#password", "not the password")
    page.click("#signin-submit")
    page.wait_for_selector("#signin-error:not([hidden])")
    assert "wrong username or password" in page.text_content("#signin-error")
    assert page.evaluate("() => sessionStorage.getItem('neckstudy.token')") is None

    page.fill("#password", tab.server.admin_password)
    page.click("#signin-submit")
    page.wait_for_url(f"{tab.base}/studies")  # back where the visitor was going
    tab.wait_ready()
    assert page.text_content("#who") == "admin (admin)"
    with tab.api() as http:
        assert http.get("/auth/me").json()["username"] == "admin"
        token = tab.token

        page.click("#sign-out")
        page.wait_for_url(f"{tab.base}/signin")
        assert page.evaluate("() => sessionStorage.getItem('neckstudy.token')") is None
        # Signing out revoked the token on the server, not only in the tab.
        r = http.get("/auth/me", headers={"Authorization": f"Bearer {token}"})
        assert r.status_code == 401, r.text


def test_the_home_page_has_no_demo_panel_on_a_lab_server(dashboard: Dashboard) -> None:
    page = dashboard.page
    with page.expect_response(lambda r: r.url.endswith("/api/v1/demo")) as response:
        dashboard.goto("/")
    assert response.value.status == 200 and response.value.json()["enabled"] is False
    page.wait_for_timeout(200)  # the answer is rendered
    assert page.is_hidden("#demo")


def test_every_page_fits_the_screen_with_touch_sized_controls(sized: Dashboard) -> None:
    with sized.api() as http:  # a study with a session, so the pages show one
        study = http.post("/studies", json={"name": f"layout-{sized.viewport}", "protocol": "vr_four_tasks"})
        code = http.post("/participants", json={}).json()["code"]
        session = http.post(f"/studies/{study.json()['id']}/sessions", json={"participant": code}).json()
    detail = {
        "studies-detail": f"/studies?id={study.json()['id']}",
        "runner-session": f"/runner?session={session['id']}",
    }
    for name, path in ({(p.strip("/") or "home"): p for p in PAGES} | detail).items():
        page = sized.goto(path)
        page.wait_for_timeout(300)  # fonts and late layout settle
        sized.shot(name, full_page=True)
        assert page.evaluate(OVERFLOW_JS) <= 1, f"{path} scrolls sideways at {sized.viewport}"
        small = [t for t in page.evaluate(TARGETS_JS) if t["height"] < TOUCH_PX - 0.5]
        assert not small, f"{path}: controls under {TOUCH_PX} px at {sized.viewport}: {small}"


def test_a_study_from_a_bundled_protocol_shows_its_snapshot(dashboard: Dashboard) -> None:
    page = dashboard.goto("/studies")
    with dashboard.api() as http:
        bundled = http.get("/protocols/vr_four_tasks").json()
    page.select_option("#study-protocol", "vr_four_tasks")
    assert "controllers: quadrant, vector, mlp, lstm" in page.text_content("#protocol-summary")
    page.fill("#study-name", "snapshot-check")
    page.fill("#study-title", "Snapshot check")
    page.click("#create-submit")
    page.wait_for_selector("#study-detail:not([hidden])")
    assert "Snapshot check (vr, study" in page.text_content("#detail-title")
    assert page.locator("#study-list a[data-study='snapshot-check']").count() == 1

    rows = page.locator("#snapshot table").nth(1).locator("tbody tr")
    assert rows.count() == len(bundled["tasks"])
    for i, task in enumerate(bundled["tasks"]):
        cells = rows.nth(i).locator("td").all_text_contents()
        assert cells[:3] == [task["name"], f"{task['familiarization_s']:g}", f"{task['trial_s']:g}"]
    facts = page.text_content("#snapshot")
    assert ", ".join(bundled["controllers"]) in facts and str(bundled["randomization"]["seed"]) in facts
    dashboard.shot("studies-snapshot", full_page=True)

    # The same name again: the API's refusal is shown with its reason.
    dashboard.expect_refusal(409, r"/api/v1/studies$")
    page.fill("#study-name", "snapshot-check")
    page.click("#create-submit")
    message = page.locator(".message.error").last
    message.wait_for()
    assert message.text_content().startswith("Creating the study failed (409)")

    # A protocol of one's own is checked by the server, which names the field.
    dashboard.expect_refusal(422, r"/api/v1/protocols/validate$")
    page.select_option("#study-protocol", "__yaml__")
    page.fill("#study-yaml", BAD_PROTOCOL)
    page.click("#validate-yaml")
    page.locator(".message.error", has_text="Validating the protocol failed (422)").wait_for()
    assert "tasks.0.trial_s" in page.locator(".message.error").last.text_content()


def test_register_a_participant_with_demographics_and_consent(dashboard: Dashboard) -> None:
    page = dashboard.goto("/participants")
    page.fill("#age", "34")
    page.select_option("#sex", "female")
    page.select_option("#vr-experience", "some")
    page.select_option("#glasses", "true")
    page.check("#consent")
    page.fill("#consent-version", "v2")
    page.click("#register-submit")
    code = page.locator("#new-code").text_content()
    page.locator(f"#participant-list [data-code='{code}']").wait_for()
    dashboard.shot("participants-registered", full_page=True)

    with dashboard.api() as http:
        detail = http.get(f"/participants/{code}", params={"include_demographics": True}).json()
    assert (detail["age"], detail["sex"], detail["vr_experience"], detail["glasses"]) == (
        34,
        "female",
        "some",
        True,
    )
    assert [c["version"] for c in detail["consents"]] == ["v2"]

    page.fill("#filter", code[:4])
    assert page.locator(f"[data-code='{code}']").count() == 1
    page.fill("#filter", "NO SUCH CODE")
    assert page.locator("[data-code]").count() == 0


def test_the_funnel_shows_each_controller_per_layer_with_its_reason(dashboard: Dashboard) -> None:
    with dashboard.api() as http:
        layers = http.get("/funnel").json()["layers"]
    page = dashboard.goto("/funnel")
    assert layers["sim"], "the shipped screening result names the controllers"
    for name, entry in layers["sim"].items():
        row = page.locator("tr", has=page.locator(f"[data-controller='{name}']"))
        sim = row.locator("td").nth(1)
        assert sim.locator(f"[data-status='{entry['status']}']").count() == 1
        assert entry["reason"] in sim.text_content()
    dashboard.shot("funnel", full_page=True)
