"""`neckstudy data synth`: synthetic participants' recordings in the raw Unity layout."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated

import typer
from tqdm import tqdm

from app.gaze.raw import canonical_task
from app.gaze.synthetic.generate import (
    draw_participant,
    generate_session,
    participant_id,
    session_plan,
    write_score_record,
)
from app.gaze.synthetic.model import params_as_dict
from app.gaze.trial import TASKS

MAX_DURATION_S = 600.0  # DC trials last 90 s; longer ones are almost certainly a typo


def _tasks(names: list[str] | None) -> tuple[str, ...]:
    if not names:
        return TASKS
    out = []
    for name in names:
        for part in name.split(","):
            try:
                out.append(canonical_task(part.strip()))
            except ValueError:
                raise typer.BadParameter(
                    f"unknown task {part.strip()!r}; use {', '.join(TASKS)} (or the file names)",
                    param_hint="--tasks",
                ) from None
    return tuple(dict.fromkeys(out))


def synth(
    participants: Annotated[
        int, typer.Option("--participants", min=1, help="how many synthetic participants")
    ],
    out: Annotated[
        Path, typer.Option("--out", help="dataset folder to write (Users/, Objects/ are created)")
    ],
    seed: Annotated[int, typer.Option("--seed", help="population seed: same seed, same files")] = 0,
    tasks: Annotated[
        list[str] | None,
        typer.Option("--tasks", help="tasks to run (repeat or comma-separate; default: all four)"),
    ] = None,
    trials: Annotated[int, typer.Option("--trials", min=1, max=100, help="trials per task")] = 3,
    duration: Annotated[float, typer.Option("--duration", help="seconds per trial (DC: 90)")] = 90.0,
) -> None:
    """Simulate participants doing the VR tasks; write User/Object files, ScoreRecord.txt and synthetic.json.

    IDs are synth000, synth001, ...; the files load like the real recordings (`neckstudy data inspect`).
    """
    chosen = _tasks(tasks)
    if not 0.0 < duration <= MAX_DURATION_S:
        raise typer.BadParameter(
            f"must be in (0, {MAX_DURATION_S:.0f}] seconds, got {duration}", param_hint="--duration"
        )
    if out.exists() and not out.is_dir():
        raise typer.BadParameter(f"{out} exists and is not a folder", param_hint="--out")
    out.mkdir(parents=True, exist_ok=True)
    plan = session_plan(chosen, trials)
    sessions = {}
    started = time.perf_counter()
    with tqdm(total=participants * len(plan), desc="synth", unit="trial") as bar:
        for number in range(participants):
            sessions[number] = generate_session(
                out, number, seed=seed, tasks=chosen, trials=trials, duration=duration, progress=bar.update
            )
    write_score_record(out / "ScoreRecord.txt", sessions)
    manifest = {
        "seed": seed,
        "tasks": list(chosen),
        "trials": trials,
        "duration_s": duration,
        "participants": {
            participant_id(n): {
                "params": params_as_dict(draw_participant(seed, n)),
                "scores": {f"{t.trial.task}_{t.trial.index}": [t.score, t.total] for t in trials_},
            }
            for n, trials_ in sessions.items()
        },
    }
    (out / "synthetic.json").write_text(json.dumps(manifest, indent=2))
    elapsed = time.perf_counter() - started
    typer.echo(
        f"wrote {participants} participant(s) x {len(plan)} trial(s) to {out} "
        f"(Users/, Objects/, ScoreRecord.txt, synthetic.json) in {elapsed:.1f} s"
    )
