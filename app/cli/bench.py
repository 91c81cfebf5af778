"""`neckstudy bench`: run benchmark sections in one process, print a table, write JSON."""

from __future__ import annotations

import importlib
import json
import platform
import time
from pathlib import Path
from typing import Annotated

import typer

from app.bench.figures import Figure, format_table

# section name -> module exposing `run(quick: bool) -> list[Figure]`
SECTIONS: dict[str, str] = {
    "loading": "app.bench.loading",
    "rollout": "app.bench.rollout",
    "live_step": "app.bench.live_step",
    "live": "app.bench.live",
    "fk": "app.bench.brace_fk",
    "exo": "app.bench.exo",
}


def bench(
    section: Annotated[list[str] | None, typer.Option(help="sections to run (default: all)")] = None,
    out: Annotated[Path, typer.Option(help="JSON file for the figures")] = Path("bench.json"),
    quick: Annotated[bool, typer.Option(help="smaller workloads, for a smoke run")] = False,
) -> None:
    """Measure the project's paths against naive baselines run in this same process."""
    chosen = section or list(SECTIONS)
    unknown = [s for s in chosen if s not in SECTIONS]
    if unknown:
        raise typer.BadParameter(f"unknown section(s) {unknown}; choose from {sorted(SECTIONS)}")
    figures: list[Figure] = []
    for name in chosen:
        typer.echo(f"[bench] {name} ...", err=True)
        figures += importlib.import_module(SECTIONS[name]).run(quick=quick)
    typer.echo(format_table(figures))
    meta = {"time": time.strftime("%Y-%m-%dT%H:%M:%S"), "machine": platform.machine(), "quick": quick}
    out.write_text(json.dumps({"meta": meta, "figures": [f.as_dict() for f in figures]}, indent=2))
    typer.echo(f"wrote {out}", err=True)
