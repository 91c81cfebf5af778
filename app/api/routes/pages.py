"""HTML pages outside /api/v1: the experimenter dashboard, the installed viser client at /viewer, the
participant's page and the QR code of its link.

The dashboard is static HTML/JS/CSS from `static/`; every page signs in through the REST API itself
(the token lives in the browser's sessionStorage), so these routes serve files and know no user.

The participant's page embeds the participant scene's viewer, whose ViserServer runs on its own
loopback port per live session; the page connects through the signed-in proxy on this server's port
(`WS /api/v1/participant/viewer`, app/api/routes/viewers.py). It learns whether a scene runs, and when
a new one replaced it, from the port that `GET /participant/{token}/viewer` gives, which asks the
callable stored by `set_viewer_lookup` (session id -> port, None while no participant scene runs).
"""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import segno
import viser
from fastapi import APIRouter, FastAPI, Header, HTTPException, Request, Response
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, HTMLResponse

from app.api.deps import UNKNOWN_PARTICIPANT_TOKEN, CurrentExperimenter, DbId, SessionDep
from app.config import PROJECT_ROOT
from app.db.models import StudySession
from app.db.session_flow import session_for_participant_token

router = APIRouter(include_in_schema=False)

# The installed package's build, never a copy: the browser's protocol version must equal the
# server's or viser rejects the connection. The build is one self-contained index.html today.
VIEWER_BUILD = Path(viser.__file__).resolve().parent / "client" / "build"
STATIC_DIR = PROJECT_ROOT / "static"
PARTICIPANT_PAGE = STATIC_DIR / "participant.html"
VIEWER_LOOKUP = "viewer_port_for_session"  # app.state attribute: Callable[[int], int | None]

# Pages and their scripts are revalidated on every load: a page never runs an older deployment's scripts.
REVALIDATE = {"Cache-Control": "no-cache"}
# Dashboard path -> page file in static/.
DASHBOARD_PAGES = {
    "/": "index.html",
    "/signin": "signin.html",
    "/studies": "studies.html",
    "/participants": "participants.html",
    "/runner": "runner.html",
    "/results": "results.html",
    "/funnel": "funnel.html",
}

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


def participant_viewer_port(app: FastAPI, session_id: int) -> int | None:
    """The port of the session's participant viewer by the lookup, None while none runs (or none is set)."""
    lookup: Callable[[int], int | None] | None = getattr(app.state, VIEWER_LOOKUP, None)
    return None if lookup is None else lookup(session_id)


def _file_under(root: Path, asset: str, headers: dict[str, str] | None = None) -> FileResponse:
    """A file below `root` by a relative path that cannot leave it (404 otherwise)."""
    parts = asset.replace("\\", "/").split("/")
    if any(part in ("", ".", "..") for part in parts):
        raise HTTPException(404)
    path = root.joinpath(*parts)
    if not path.is_file():
        raise HTTPException(404)
    return FileResponse(path, headers=headers)


def _dashboard_page(filename: str) -> Callable[[], FileResponse]:
    def read_page() -> FileResponse:
        return FileResponse(STATIC_DIR / filename, media_type="text/html", headers=REVALIDATE)

    read_page.__doc__ = f"The dashboard page static/{filename}."
    return read_page


for _path, _filename in DASHBOARD_PAGES.items():
    router.add_api_route(_path, _dashboard_page(_filename), methods=["GET"], name=f"page_{_filename[:-5]}")


@router.get("/favicon.ico")
def read_favicon() -> FileResponse:
    """The dashboard's icon, also for pages that name none (browsers ask for this path)."""
    return FileResponse(STATIC_DIR / "favicon.svg", media_type="image/svg+xml")


@router.get("/static/{asset:path}")
def read_static(asset: str) -> FileResponse:
    """The dashboard's scripts and styles."""
    return _file_under(STATIC_DIR, asset, REVALIDATE)


@router.get("/viewer")
@router.get("/viewer/")
def read_viewer() -> FileResponse:
    """viser's client; open as `/viewer/?websocket=<URL-encoded ws://HOST/api/v1/...viewer?token=...>`."""
    return FileResponse(VIEWER_BUILD / "index.html", media_type="text/html")


@router.get("/viewer/{asset:path}")
def read_viewer_asset(asset: str) -> FileResponse:
    """A file of viser's client build, by a relative path that cannot leave the build directory."""
    return _file_under(VIEWER_BUILD, asset)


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
    return {"port": participant_viewer_port(request.app, ss.id)}


@router.get("/sessions/{session_id}/participant-qr.svg")
def read_participant_qr(
    session_id: DbId,
    request: Request,
    db: SessionDep,
    _user: CurrentExperimenter,
    x_participant_token: Annotated[str, Header(min_length=1, max_length=200)],
) -> Response:
    """A QR code of the session's participant link, for a tablet or headset browser to scan.

    Only the token's hash is stored, so the dashboard sends the token it was shown at the session's
    start (in a header: it stays out of access logs); the code encodes the link as this request's
    host sees it.
    """
    ss = session_for_participant_token(db, x_participant_token)
    if ss is None or ss.id != session_id:
        raise HTTPException(404, UNKNOWN_PARTICIPANT_TOKEN)
    link = str(request.url_for("read_participant_page", token=x_participant_token))
    return Response(qr_svg(link), media_type="image/svg+xml", headers={"Cache-Control": "no-store"})


def qr_svg(text: str) -> bytes:
    """`text` as a QR code in a standalone SVG (error correction M: it still scans when smudged)."""
    svg = io.BytesIO()
    segno.make(text, error="m").save(svg, kind="svg", xmldecl=False, scale=6, border=2)
    return svg.getvalue()
