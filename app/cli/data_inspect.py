"""`neckstudy data inspect PATH`: one line per trial found under PATH, in either recording layout."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from tqdm import tqdm

from app.gaze.discover import find_score_files, find_trials, load_trial
from app.gaze.raw import RecordingError
from app.gaze.scores import load_scores
from app.gaze.trial import Trial

_HEAD = ("participant", "layout", "task", "trial", "rows", "Hz", "seconds", "blink L", "blink R", "targets")


def _row(trial: Trial, layout: str) -> tuple[str, ...]:
    span_s = (trial.t_ms[-1] - trial.t_ms[0]) / 1000.0
    hz = (len(trial) - 1) / span_s if span_s > 0 else float("nan")
    targets = "-" if trial.targets is None else f"yes ({len(trial.targets.t_ms)})"
    return (
        trial.participant,
        layout,
        trial.task,
        str(trial.index),
        str(len(trial)),
        f"{hz:.1f}",
        f"{span_s:.1f}",
        f"{100 * (1 - trial.valid_left.mean()):.1f}%",
        f"{100 * (1 - trial.valid_right.mean()):.1f}%",
        targets,
    )


def _table(rows: list[tuple[str, ...]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(2)


def inspect(
    path: Annotated[Path, typer.Argument(help="dataset folder, Users folder or one trial file")],
    head_rows: Annotated[
        bool, typer.Option("--head-rows", help="count only head-change rows (~90 Hz), as the 90 Hz files")
    ] = False,
) -> None:
    """List participants, tasks and trials with rows, rate, duration, blinks and target files."""
    if not path.exists():
        raise _fail(f"no such file or folder: {path}")
    refs = find_trials(path)
    if not refs:
        raise _fail(f"no trial recordings found under {path} (expected Users/User*_Task_t.txt or .csv)")
    rows = [_HEAD]
    total = 0
    try:
        for ref in tqdm(refs, desc="loading", unit="file", disable=None, leave=False):
            trial = load_trial(ref, rows="head" if head_rows else "tracker")
            rows.append(_row(trial, ref.layout))
            total += len(trial)
        books = [(p, load_scores(p)) for p in find_score_files(path)]
    except (RecordingError, OSError) as e:
        raise _fail(str(e)) from None
    typer.echo(_table(rows))
    participants = len({(r.layout, r.participant) for r in refs})
    typer.echo(f"\n{len(refs)} trials, {participants} participants, {total} rows")
    for p, book in books:
        typer.echo(f"scores: {p.name}: {len(book.sessions)} sessions ({', '.join(book.participants)})")
