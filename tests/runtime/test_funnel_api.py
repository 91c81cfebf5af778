"""GET /funnel: the shipped screening result as the sim layer, studies as the vr/exo layers."""

from __future__ import annotations

import random

from tests.utils.study import create_study, login, make_experimenter, register, run_session, start_session


def test_funnel_shows_sim_results_and_study_points(client, db_url) -> None:  # type: ignore[no-untyped-def]
    make_experimenter(db_url)
    auth = login(client)
    study = create_study(client, auth, "exo_symbol_wall")
    session = start_session(client, auth, study["id"], register(client, auth))
    run_session(client, auth, session["id"], random.Random(3))
    r = client.get("/api/v1/funnel", headers=auth)
    assert r.status_code == 200, r.text
    layers = r.json()["layers"]
    assert layers["sim"]["mlp"]["variant"] == "mlp-h16_16"
    assert layers["sim"]["mlp"]["status"] == "passed"
    assert (
        layers["sim"]["quadrant"]["status"] == "rejected" and "median" in layers["sim"]["quadrant"]["reason"]
    )
    assert set(layers["exo"]) == {"quadrant", "vector", "mlp"}
    assert sum(v["points"] for v in layers["exo"].values()) == 1.0
    assert layers["vr"] == {}
    assert client.get("/api/v1/funnel", headers={"Authorization": "Bearer nope"}).status_code == 401
