"""A whole exo session of the paper's protocol from the dashboard, with clicks and keys only.

The bundled `exo_symbol_wall` protocol (familiarization, two comparisons of two trials). The
simulated searcher and a simulated brace first run at real time: F counts finds on the server,
Space is the EMERGENCY STOP (the brace is held, the trial ends aborted with a safety event and is
repeated). Then the source is detached and a trial is run by hand as with a real participant: F
counts on the page, "End now" asks for the score, prefilled with the count. The rest runs on the
simulated participant at 100x. The results page and the CSV export agree.
"""

from __future__ import annotations

import pytest

from tests.api.browser.dashboard import Dashboard
from tests.api.browser.runner import (
    Drive,
    attach,
    create_study,
    download_csv,
    press_and_wait,
    register_and_start,
    step,
)

pytestmark = pytest.mark.slow

FOUND_JS = "() => Number(document.querySelector('#found-count').textContent)"


def test_a_whole_exo_session_from_the_runner(dashboard: Dashboard) -> None:
    board = dashboard
    page = board.page
    study_id = create_study(board, "exo-browser", protocol="exo_symbol_wall")
    _code, session_id = register_and_start(board, study_id, age="45")
    assert page.is_visible("#estop") and page.is_visible("#exo-panel")
    assert page.text_content("#key-space") == "EMERGENCY STOP (exo)"
    assert page.input_value("#source") == "simulated_wall"  # the exo layer's simulated participant

    # Real time: the finds count on the server, then the emergency stop.
    attach(page, "simulated_wall", speed=1)
    first = step(page)
    page.keyboard.press("Enter")
    page.wait_for_function(
        "(s) => document.body.dataset.step === s", arg=first.replace(":pending", ":running")
    )
    before = page.evaluate(FOUND_JS)
    for _ in range(2):
        page.keyboard.press("f")
        page.wait_for_function("() => !document.body.dataset.busy")
    page.wait_for_function(f"() => ({FOUND_JS})() >= {before + 2}")
    board.shot("runner-exo-running")
    stopped_trial = int(first.split(":")[1])
    repeated = press_and_wait(page, "Space")
    assert repeated.endswith(":pending") and repeated != first
    page.locator("#estop-status", has_text="EMERGENCY STOP at").wait_for()
    with board.api() as http:
        events = http.get(f"/trials/{stopped_trial}/safety-events").json()
    assert events, "the emergency stop is a safety event of the trial"
    page.locator("#safety-events", has_text=events[-1]["kind"]).wait_for()
    board.shot("runner-exo-estop")

    # By hand, as with a real participant: the familiarization ended early, a trial scored by its finds.
    page.click("#detach")
    page.wait_for_selector("#viewer-none:not([hidden])")
    press_and_wait(page, "Enter")
    page.click("#end-now")  # "End familiarization"
    page.wait_for_function("() => /^trial:\\d+:pending$/.test(document.body.dataset.step)")
    hand_trial = int(step(page).split(":")[1])
    press_and_wait(page, "Enter")
    for _ in range(3):
        page.keyboard.press("f")
    assert page.evaluate(FOUND_JS) == 3
    page.click("#end-now")  # "End now, enter score"
    page.wait_for_selector("#score-panel:not([hidden])")
    assert (page.input_value("#score"), page.input_value("#max-score")) == ("3", "48")
    board.shot("runner-exo-score")
    press_and_wait(page, "Enter")  # in the score field: submits it

    # The rest on the simulated participant, sped up, with the live view hidden (its rendering is slow here).
    attach(page, "simulated_wall", speed=100)
    page.click("#toggle-view")
    Drive(page).until_finished()
    page.wait_for_selector("#finished:not([hidden])")
    board.shot("runner-exo-finished", full_page=True)

    results = board.goto(f"/results?study={study_id}")
    results.wait_for_function(
        "() => [...document.querySelectorAll('#points tbody td:last-child')]"
        ".reduce((s, td) => s + Number(td.textContent), 0) === 1"
    )
    with board.api() as http:
        available = [
            a["name"] for a in http.get(f"/studies/{study_id}/analysis").json()["analyses"] if a["available"]
        ]
    assert "exo_table" in available
    for name in available:
        results.wait_for_function(
            "(n) => document.querySelector(`img[data-figure='${n}']`)?.naturalWidth > 0", arg=name
        )
    board.shot("results-exo", full_page=True)
    trials = {int(r["trial_id"]): r for r in download_csv(board, results, "trials.csv")}
    assert (float(trials[hand_trial]["score"]), float(trials[hand_trial]["max_score"])) == (3.0, 48.0)
    assert trials[stopped_trial]["status"] == "aborted"
    assert [r["status"] for r in trials.values() if r["session_id"] == str(session_id)].count("finished") == 5
