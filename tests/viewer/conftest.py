"""Viewer fixtures: both scenes on free ports, closed after the test; a Chromium per test module."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from app.viewer.experimenter import ExperimenterScene
from app.viewer.participant import ParticipantScene


@pytest.fixture
def participant_scene() -> Iterator[ParticipantScene]:
    scene = ParticipantScene.create()
    try:
        yield scene
    finally:
        scene.close()


@pytest.fixture
def experimenter_scene() -> Iterator[ExperimenterScene]:
    scene = ExperimenterScene.create()
    try:
        yield scene
    finally:
        scene.close()


@pytest.fixture
def app(settings):  # type: ignore[no-untyped-def]
    """The API app with the pages router (included here until app.api.main includes it)."""
    from app.api.main import create_app
    from app.api.routes import pages

    application = create_app(settings)
    if not any(getattr(route, "path", None) == "/viewer" for route in application.routes):
        application.include_router(pages.router)
    return application


@pytest.fixture
def study_session(app, db_url):  # type: ignore[no-untyped-def]
    """A signed-in experimenter's fresh VR session: (auth header, session JSON with the token)."""
    from fastapi.testclient import TestClient

    from tests.utils.study import login, make_experimenter, new_session

    make_experimenter(db_url, "alice")
    with TestClient(app) as client:
        auth = login(client, "alice")
        yield auth, new_session(client, auth)
