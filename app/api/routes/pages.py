"""HTML pages outside /api/v1: the installed viser client at /viewer and the participant's page.

The participant's page embeds the participant scene's viewer, whose ViserServer runs on its own port
per live session. The page learns that port from `GET /participant/{token}/viewer`, which asks the
callable stored by `set_viewer_lookup` (session id -> port, None while no participant scene runs).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import viser
from fastapi import APIRouter, FastAPI, HTTPException, Request
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, HTMLResponse

from app.api.deps import UNKNOWN_PARTICIPANT_TOKEN, SessionDep
from app.config import PROJECT_ROOT
from app.db.models import StudySession
from app.db.session_flow import session_for_participant_token

router = APIRouter(include_in_schema=False)

# The installed package's build, never a copy: the browser's protocol version must equal the
# server's or viser rejects the connection. The build is one self-contained index.html today.
VIEWER_BUILD = Path(viser.__file__).resolve().parent / "client" / "build"
PARTICIPANT_PAGE = PROJECT_ROOT / "static" / "participant.html"
VIEWER_LOOKUP = "viewer_port_for_session"  # app.state attribute: Callable[[int], int | None]

Token = Annotated[str, PathParam(min_length=1, max_length=200)]

_UNKNOWN_LINK = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Unknown link</title></head>
<body style="font-family: system-ui, sans-serif; margin: 3rem">
<h1>This link is not valid</h1><p>Please ask the experimenter for the link to your session.</p>
</body></html>
"""


def set_viewer_lookup(app: FastAPI, lookup: Callable[[int], int | None]) -> None:
    """Tell the participant pages of `app` where each session's participant viewer listens.

    Args:
        app: the application whose pages ask.
        lookup: study-session id -> port of that session's live `ParticipantScene`, or None when
            none runs (the page then says it is waiting for the experimenter).
    """
    setattr(app.state, VIEWER_LOOKUP, lookup)


@router.get("/viewer")
@router.get("/viewer/")
def read_viewer() -> FileResponse:
    """viser's client; open as `/viewer/?websocket=ws://HOST:PORT`."""
    return FileResponse(VIEWER_BUILD / "index.html", media_type="text/html")


@router.get("/viewer/{asset:path}")
def read_viewer_asset(asset: str) -> FileResponse:
    """A file of viser's client build, by a relative path that cannot leave the build directory."""
    parts = asset.replace("\\", "/").split("/")
    if any(part in ("", ".", "..") for part in parts):
        raise HTTPException(404)
    path = VIEWER_BUILD.joinpath(*parts)
    if not path.is_file():
        raise HTTPException(404)
    return FileResponse(path)


@router.get("/participant/{token}", response_model=None)
def read_participant_page(token: Token, db: SessionDep) -> HTMLResponse | FileResponse:
    """The participant's full-screen page (the token in the link is the session's participant token)."""
    if session_for_participant_token(db, token) is None:
        return HTMLResponse(_UNKNOWN_LINK, status_code=404)
    return FileResponse(PARTICIPANT_PAGE, media_type="text/html", headers={"Cache-Control": "no-store"})


@router.get("/participant/{token}/viewer")
def read_participant_viewer(token: Token, request: Request, db: SessionDep) -> dict[str, int | None]:
    """The port of this session's participant viewer, null while none runs."""
    ss: StudySession | None = session_for_participant_token(db, token)
    if ss is None:
        raise HTTPException(404, UNKNOWN_PARTICIPANT_TOKEN)
    lookup: Callable[[int], int | None] | None = getattr(request.app.state, VIEWER_LOOKUP, None)
    return {"port": None if lookup is None else lookup(ss.id)}
