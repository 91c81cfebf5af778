"""Write every analysis of a study to a folder: `{name}.json`, `.csv`, `.png`, `.svg` and `index.json`."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from tqdm import tqdm

from app.analysis.catalog import Inputs, analyses_for, run
from app.analysis.figures import FORMATS, render


def csv_text(rows: list[dict[str, Any]]) -> str:
    """Rows as CSV with a header from the first row's keys (empty text for no rows)."""
    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    return buffer.getvalue()


def json_text(data: dict[str, Any]) -> str:
    """Strict JSON (a NaN would be a bug, not a value a reader could parse)."""
    return json.dumps(data, indent=2, allow_nan=False) + "\n"


def write_study_report(inputs: Inputs, out: Path, *, progress: bool = True) -> dict[str, Any]:
    """Run every analysis that applies to the study and write its data, table and figures.

    Args:
        inputs: the study (and optionally its exo study and the screening result).
        out: the folder (created if needed).
        progress: show a progress bar on stderr.

    Returns:
        The index also written to `out/index.json`: {"study", "written": {name: [files]},
        "skipped": {name: reason}}.
    """
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, list[str]] = {}
    skipped: dict[str, str] = {}
    analyses = analyses_for(inputs.records.study.layer)
    bar = tqdm(analyses, desc="report", unit="analysis", disable=not progress)
    for analysis in bar:
        bar.set_postfix_str(analysis.name)
        reason = analysis.missing(inputs)
        if reason is not None:
            skipped[analysis.name] = reason
            continue
        data = run(analysis, inputs)
        fig = analysis.plot(data)
        files = {
            f"{analysis.name}.json": json_text(data).encode(),
            f"{analysis.name}.csv": csv_text(analysis.table(data)).encode(),
        } | {f"{analysis.name}.{fmt}": render(fig, fmt) for fmt in FORMATS}
        for name, content in files.items():
            (out / name).write_bytes(content)
        written[analysis.name] = list(files)
    index = {"study": inputs.records.study.name, "written": written, "skipped": skipped}
    (out / "index.json").write_text(json_text(index))
    return index
