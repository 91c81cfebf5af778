"""A protocol naming a controller the server cannot load is refused when the study is created."""

from __future__ import annotations

PROTOCOL = """
name: unknown_ctrl
title: Unknown controller
version: 1
layer: vr
controllers: [quadrant, teleport]
tasks: [{name: rapid_search, familiarization_s: 0, trial_s: 10}]
comparison: {scheme: knockout, allow_no_preference: true, tie_policy: random_advance}
scoring: {source: task_engine, normalization: none, average_repeats: true}
randomization: {seed: 1}
"""


def test_unknown_controller_gets_422_naming_it(client, auth) -> None:  # type: ignore[no-untyped-def]
    r = client.post("/api/v1/studies", json={"name": "u1", "protocol_yaml": PROTOCOL}, headers=auth)
    assert r.status_code == 422
    assert "'teleport' is not an available controller" in r.text
    ok = PROTOCOL.replace("teleport", "lstm-h16")  # any shipped variant is fine
    assert (
        client.post("/api/v1/studies", json={"name": "u2", "protocol_yaml": ok}, headers=auth).status_code
        == 201
    )
