"""A whole VR session of the paper's protocol from the dashboard, with clicks and keys only.

The study: the paper's `vr_four_tasks` protocol with 10 s trials instead of 30 s, typed into the
studies page as YAML (on this shared 2-core machine a sped-up trial still costs its ticks: 28
trials of 30 s took over two minutes under load); its familiarization is long enough to be stopped
at real time. A participant registered with consent, a session started from the participant's
row. In the runner the simulated participant runs first at real time (a trial started after a
lead-in and stopped with Space is repeated), then at 100x with the live view hidden for the whole
session: Enter starts every trial, 1/2/0 answer, U undoes an answer once (audited). Meanwhile the
results page, open in another tab, fills in by itself; its CSV exports agree with the session.
"""

from __future__ import annotations

import time

import httpx
import pytest

from app.api.routes.pages import qr_svg
from tests.api.browser.dashboard import Dashboard
from tests.api.browser.runner import (
    Drive,
    attach,
    create_study,
    download_csv,
    live_view,
    press_and_wait,
    register_and_start,
    short_protocol,
    step,
)

pytestmark = pytest.mark.slow

TASKS = 4
TRIALS_PER_TASK = 7  # familiarization, then 3 comparisons of 2 trials (knockout of 4)
PROTOCOL = short_protocol("vr_four_tasks", trial_s=10, familiarization_s=60)
# The results page's points table: the sum of its "Total" column.
POINTS_TOTAL_JS = """() => [...document.querySelectorAll('#points tbody tr td:last-child')]
  .reduce((sum, td) => sum + Number(td.textContent), 0)"""


def test_a_whole_vr_session_from_the_runner(dashboard: Dashboard) -> None:
    board = dashboard
    page = board.page
    study_id = create_study(board, "vr-browser", yaml=PROTOCOL)
    code, session_id = register_and_start(board, study_id, age="27")
    assert page.text_content("#session-title") == f"Session {session_id} · {code}"
    assert page.text_content("#step-task") == "linear pursuit"
    board.shot("runner-new")

    # The results page, in its own tab from the start: nothing finished yet.
    # The first answer is undone at once: a figure the results tab saw listed as available just
    # before may be refused as not available (422) when fetched just after; the page says so.
    board.expect_refusal(422, r"/api/v1/studies/\d+/analysis/\w+\.png$")
    results = board.new_tab(f"/results?study={study_id}")
    assert "No task finished yet" in results.text_content("#points")
    board.shot("results-empty", results, full_page=True)

    # The participant's link, and its QR code encoding exactly that link.
    link = page.get_attribute("#participant-link", "href")
    token = link.rsplit("/", 1)[1]
    page.wait_for_function("() => document.querySelector('#qr').naturalWidth > 0")
    served = httpx.get(
        f"{board.base}/sessions/{session_id}/participant-qr.svg",
        headers={"Authorization": f"Bearer {board.token}", "X-Participant-Token": token},
    )
    assert served.status_code == 200 and served.content == qr_svg(link)
    participant = board.context.new_page()
    board.watch(participant)
    participant.goto(link)
    participant.wait_for_selector("#notice-text")

    # At real time: Enter starts the familiarization after a one-second lead-in; Space stops it.
    attach(page, "simulated", speed=1, lead_in=1)
    participant.wait_for_selector("#viewer:not([hidden])")  # the participant's scene runs too
    first = step(page)
    page.keyboard.press("Enter")
    page.locator("#countdown", has_text="Starting in").wait_for()
    running = first.replace(":pending", ":running")
    page.wait_for_function("(s) => document.body.dataset.step === s", arg=running)
    page.locator("#countdown", has_text="left").wait_for()
    board.shot("runner-running")
    board.shot("participant-running", participant)
    participant.close()  # its software-rendered scene would slow the sped-up run on this machine
    repeated = press_and_wait(page, "Space")
    assert repeated.endswith(":pending") and repeated != first, "the stopped trial is queued again"
    with board.api() as http:
        aborted = [
            e for e in http.get(f"/sessions/{session_id}/audit").json() if e["kind"] == "trial.aborted"
        ]
    assert [e["payload"]["reason"] for e in aborted] == ["stopped by the experimenter"]

    # Sped up, the whole session from the keyboard; the first answer is undone once and changed.
    # The live view is hidden meanwhile: its software rendering would take this machine's CPU.
    attach(page, "simulated", speed=100)
    page.click("#toggle-view")
    page.wait_for_selector("#viewer-off:not([hidden])")
    undone: list[str] = []

    def undo_first_answer(drive: Drive) -> bool:
        if undone:
            return False
        asked = step(page)
        board.shot("runner-answer")
        assert page.text_content("#first-label") != page.text_content("#second-label")  # the blinded labels
        press_and_wait(page, "1")
        assert press_and_wait(page, "u") == asked, "undo reopens the same comparison"
        undone.append(asked)
        return True

    drive = Drive(page)
    started = time.monotonic()
    drive.until_finished(on_answer=undo_first_answer)
    seconds = time.monotonic() - started
    print(f"VR session from the runner: {drive.trials} trials, {drive.answered} answers in {seconds:.1f} s")
    assert drive.trials == TASKS * TRIALS_PER_TASK
    assert drive.answered == TASKS * 3
    page.wait_for_selector("#finished:not([hidden])")
    page.click("#toggle-view")
    live_view(page)  # shown again, connected
    board.shot("runner-finished", full_page=True)

    with board.api() as http:
        session = http.get(f"/sessions/{session_id}").json()
        audit = [e["kind"] for e in http.get(f"/sessions/{session_id}/audit").json()]
        index = http.get(f"/studies/{study_id}/analysis").json()["analyses"]
    assert session["status"] == "finished"
    assert audit.count("comparison.undone") == 1 and audit.count("comparison.answered") == TASKS * 3 + 1

    # The results tab filled in by itself: every task's point, and each available figure.
    results.wait_for_function(f"() => Math.abs(({POINTS_TOTAL_JS})() - {TASKS}) < 1e-9")
    available = [a["name"] for a in index if a["available"]]
    assert available, "the finished session makes analyses available"
    for name in available:
        results.wait_for_function(
            "(n) => document.querySelector(`img[data-figure='${n}']`)?.naturalWidth > 0", arg=name
        )
    board.shot("results-filled", results, full_page=True)

    trials = [r for r in download_csv(board, results, "trials.csv") if r["session_id"] == str(session_id)]
    statuses = [r["status"] for r in trials if r["voided"] == "False"]
    assert statuses.count("finished") == TASKS * TRIALS_PER_TASK and statuses.count("aborted") == 1
    assert all(
        float(r["score"]) <= float(r["max_score"]) for r in trials if r["kind"] == "comparison" and r["score"]
    )
    points = [r for r in download_csv(board, results, "points.csv") if r["participant"] == code]
    assert sum(float(r["points"]) for r in points) == pytest.approx(TASKS)
