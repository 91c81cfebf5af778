"""`neckstudy data ...`: inspect, score and synthesize eye-head recordings."""

from __future__ import annotations

import typer

from app.cli import data_inspect, data_score, data_synth

app = typer.Typer(no_args_is_help=True, help="Eye-head recordings: inspect, score, synthesize.")
app.command("inspect")(data_inspect.inspect)
app.command("score")(data_score.score)
app.command("synth")(data_synth.synth)
