"""Property-based run of the server's own OpenAPI document: no request, valid or not, gets a 5xx.

Signed in as an admin, on a database holding a study per protocol, participants and sessions in
progress, so that generated requests reach real rows (ids are swapped for seeded ones most of the time).
"""

from __future__ import annotations

import random
import zlib
from collections import Counter
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error

from tests.utils.study import (
    create_study,
    export,
    login,
    make_experimenter,
    next_step,
    register,
    run_session,
    start_session,
    start_trial,
)

EXAMPLES_PER_OPERATION = 12
# Live operations set up a gaze source and a runtime per request (about a second each): fewer cases.
EXAMPLES_PER_LIVE_OPERATION = 3
# Operations that check credentials of their own (a password, a participant token): 401 is an answer.
OWN_CREDENTIALS = {"/api/v1/auth/token", "/api/v1/participant/view"}


@pytest.fixture
def seeded(client, db_url) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """An admin's header and the ids of real rows to aim generated requests at."""
    make_experimenter(db_url, "root", admin=True)
    auth = login(client, "root")
    vr = create_study(client, auth, "vr_four_tasks", name="vr")
    exo = create_study(client, auth, "exo_symbol_wall", name="exo")
    code = register(
        client, auth, age=30, sex="m", consent_version="v1", consent_given_at="2026-01-01T09:00:00Z"
    )
    answering = start_session(client, auth, vr["id"], code)
    run_session(client, auth, answering["id"], random.Random(0), until=lambda s: s["kind"] == "answer")
    running = start_session(client, auth, exo["id"], register(client, auth))
    start_trial(client, auth, running["next"]["trial"]["id"])
    step = next_step(client, auth, answering["id"])
    finished = [t["trial_id"] for t in export(client, auth, vr["id"], "trials")]
    return {
        "auth": auth,
        "ids": {
            "study_id": [vr["id"], exo["id"]],
            "session_id": [answering["id"], running["id"]],
            "trial_id": [running["next"]["trial"]["id"], *finished],
            "comparison_id": [step["comparison"]["id"]],
            "code": [code],
            "name": ["vr_four_tasks", "exo_symbol_wall"],
        },
    }


@pytest.mark.slow
def test_no_request_gets_a_server_error(client, seeded, request) -> None:  # type: ignore[no-untyped-def]
    # The pytest plugin's lazy `from_fixture` loader does not run under pytest 9 (it sets
    # `Node._nodeid`), so each operation gets its own Hypothesis test here, in both generation modes.
    schema = schemathesis.openapi.from_asgi("/openapi.json", client.app)
    # Signing out would revoke the token every later case uses: that operation goes last.
    operations = sorted(
        (r.ok() for r in schema.get_all_operations()), key=lambda o: o.path.endswith("/logout")
    )
    cases: Counter[str] = Counter()
    statuses: Counter[int] = Counter()
    unauthenticated: list[str] = []
    for operation in operations:
        for mode in (GenerationMode.POSITIVE, GenerationMode.NEGATIVE):

            @given(case=operation.as_strategy(generation_mode=mode))
            @settings(
                max_examples=EXAMPLES_PER_LIVE_OPERATION
                if "live" in operation.tags
                else EXAMPLES_PER_OPERATION,
                deadline=None,
                database=None,
                suppress_health_check=list(HealthCheck),
                phases=[Phase.explicit, Phase.generate],
            )
            def run(case) -> None:  # type: ignore[no-untyped-def]
                aim_at_seeded_rows(case, seeded["ids"])
                response = case.call(headers=seeded["auth"])
                cases[case.operation.label] += 1
                statuses[response.status_code] += 1
                if response.status_code == 401 and case.operation.path not in OWN_CREDENTIALS:
                    unauthenticated.append(case.operation.label)
                case.validate_response(response, checks=[not_a_server_error])

            try:
                run()
            except Unsatisfiable:
                # Nothing to make invalid (no parameters, no body): the positive run covered it.
                assert mode is GenerationMode.NEGATIVE, operation.label
    assert len(operations) >= 20 and all(cases[o.label] > 0 for o in operations)
    summary = f"schemathesis: {sum(cases.values())} cases on {len(operations)} operations, no 5xx"
    request.node.user_properties.append(("schemathesis_cases", sum(cases.values())))
    print(summary, dict(statuses))
    assert not unauthenticated, "every case is signed in"
    assert sum(n for code, n in statuses.items() if code < 300) > len(operations), "cases reach real rows"


def aim_at_seeded_rows(case, ids: dict[str, list[Any]]) -> None:  # type: ignore[no-untyped-def]
    """Swap two of three generated path values for real ones (the rest probe missing and bad ids)."""
    for name, value in list((case.path_parameters or {}).items()):
        choices = ids.get(name)
        draw = zlib.crc32(f"{name}={value}".encode())  # deterministic, unlike hash()
        if choices and draw % 3:
            case.path_parameters[name] = choices[draw % len(choices)]
