"""`neckstudy data score PATH`: replay every recorded trial that has targets and compare with ScoreRecord."""

from __future__ import annotations

from dataclasses import replace
from itertools import groupby
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from tqdm import tqdm

from app.gaze.discover import find_score_files, find_trials, load_trial
from app.gaze.raw import RecordingError
from app.gaze.scores import ScoreBook, TrialScore, load_scores
from app.geometry import DEFAULT_HEAD_ORIGIN
from app.tasks.replay import GazeModel, ReplayScore, estimate_head_origin, replay_session

_HEAD = ("participant", "task", "trial", "reproduced", "recorded", "diff", "how")
_PURSUIT = ("linear_pursuit", "arc_pursuit")


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(2)


def _parse_xyz(text: str, option: str) -> np.ndarray:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3 or not all(np.isfinite(values)):
        raise typer.BadParameter(f"expected x,y,z in metres, got {text!r}", param_hint=option)
    return np.array(values)


def _xyz(v: np.ndarray) -> str:
    return f"({', '.join(f'{x:.2f}' for x in v)})"


def _score_books(path: Path) -> list[ScoreBook]:
    """Score records next to the data: in PATH, or up to two levels above (Users/, a trial file)."""
    folder = path if path.is_dir() else path.parent
    for candidate in (folder, folder.parent, folder.parent.parent):
        files = find_score_files(candidate)
        if files:
            return [load_scores(f) for f in files]
    return []


def _recorded(books: list[ScoreBook], s: ReplayScore) -> TrialScore | None:
    for book in books:
        found = book.get(s.participant, s.task, s.index)
        if found is not None:
            return found
    return None


def _fmt(score: int | None, total: int | None, pursuit: bool, at_least: bool = False) -> str:
    text = f"{'-' if score is None else score}/{'>=' if at_least else ''}{'-' if total is None else total}"
    if pursuit and score is not None and total:
        text += f" ({100 * score / total:.1f}%)"
    return text


def _diff(s: ReplayScore, rec: TrialScore | None) -> str:
    if rec is None:
        return ""
    if s.task in _PURSUIT:
        if s.score is None or not s.total or not rec.total:
            return "-"
        return f"{100 * (s.score / s.total - rec.score / rec.total):+.1f} pp"
    ds = "?" if s.score is None else f"{s.score - rec.score:+d}"
    dt = "?" if s.total is None else f"{s.total - rec.total:+d}"
    return f"{ds}/{dt}"


def _row(s: ReplayScore, rec: TrialScore | None) -> tuple[str, ...]:
    pursuit = s.task in _PURSUIT
    recorded = "" if rec is None else _fmt(rec.score, rec.total, pursuit)
    reproduced = _fmt(s.score, s.total, pursuit, s.total_at_least)
    return (s.participant, s.task, str(s.index), reproduced, recorded, _diff(s, rec), s.note)


def _table(rows: list[tuple[str, ...]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def score(
    path: Annotated[
        Path, typer.Argument(help="dataset folder (Users/ and Objects/), Users folder or one trial")
    ],
    head_origin: Annotated[
        str, typer.Option("--head-origin", help="gaze ray origin x,y,z in metres (the files do not log it)")
    ] = ",".join(f"{v:g}" for v in DEFAULT_HEAD_ORIGIN),
    fit_head: Annotated[
        bool,
        typer.Option(
            "--fit-head", help="estimate each participant's head position from their linear trials' geometry"
        ),
    ] = False,
    eye_offset: Annotated[
        str, typer.Option("--eye-offset", help="ray origin x,y,z in the head frame, metres")
    ] = "0,0,0",
    eye: Annotated[str, typer.Option("--eye", help="combined | left | right")] = "combined",
    lag: Annotated[int, typer.Option("--lag", help="shift eye-tracker rows against frames by this many")] = 0,
) -> None:
    """Score every trial with targets by replaying its gaze and compare with ScoreRecord (docs/scoring.md)."""
    origin = _parse_xyz(head_origin, "--head-origin")
    offset = _parse_xyz(eye_offset, "--eye-offset")
    try:
        gaze = GazeModel(head_origin=tuple(origin), eye_offset=tuple(offset), eye=eye, lag=lag)  # type: ignore[arg-type]
    except ValueError as e:
        raise typer.BadParameter(str(e), param_hint="--eye") from None
    if not path.exists():
        raise _fail(f"no such file or folder: {path}")
    refs = [r for r in find_trials(path) if r.objects_path is not None]
    if not refs:
        raise _fail(f"no trials with target (Object) files found under {path}")
    rows = [_HEAD]
    try:
        books = _score_books(path)
        for participant, group in groupby(refs, key=lambda r: r.participant):
            trials = [load_trial(r) for r in tqdm(list(group), desc=participant, disable=None, leave=False)]
            here = gaze
            if fit_head:
                linear = [t for t in trials if t.task == "linear_pursuit"]
                if not linear:
                    raise _fail(f"--fit-head: participant {participant} has no linear trial with targets")
                fitted = estimate_head_origin(linear, gaze)
                here = replace(gaze, head_origin=tuple(fitted))
                typer.echo(f"{participant}: head origin estimated at {_xyz(fitted)} m")
            for s in replay_session(trials, here):
                rows.append(_row(s, _recorded(books, s)))
    except (RecordingError, ValueError, OSError) as e:  # RecordingError names the file and line
        raise _fail(str(e)) from None
    typer.echo(_table(rows))
    where = "fitted per participant" if fit_head else f"{_xyz(origin)} m"
    typer.echo(
        f"\n{len(rows) - 1} trials; head {where}, eye offset {_xyz(offset)} m, eye {eye}, lag {lag} rows"
    )
