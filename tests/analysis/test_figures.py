"""Every figure renders as PNG and SVG, and what it draws is the data it was given."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_hex
from matplotlib.patches import Rectangle

from app.analysis.catalog import ANALYSES, Inputs, get, run
from app.analysis.figures import controller_color, render, shade
from app.analysis.screening import published_screening
from tests.analysis.data import exo_records, vr_records

PNG = b"\x89PNG\r\n\x1a\n"


def inputs_for(name: str) -> Inputs:
    found = published_screening(Path("/nonexistent"))
    assert found is not None, "the shipped screening result"
    if name == "exo_table" or name in ("strengths", "order_effects", "normalized_scores"):
        return Inputs(exo_records(), screening=found[1])
    return Inputs(vr_records(), exo_records(), screening=found[1])


@pytest.mark.parametrize("name", list(ANALYSES))
def test_each_figure_renders_as_png_and_svg_from_json_safe_data(name: str) -> None:
    inputs = inputs_for(name)
    analysis = get(name, inputs)
    data = run(analysis, inputs)
    assert json.loads(json.dumps(data, allow_nan=False)) == data, "JSON-serialisable, finite"
    fig = analysis.plot(data)
    png, svg = render(fig, "png"), render(fig, "svg")
    assert png.startswith(PNG) and len(png) > 5_000
    assert ET.fromstring(svg).tag.endswith("svg")
    fresh = render(analysis.plot(data), "svg")
    assert render(analysis.plot(data), "svg") == fresh, "identical data, identical SVG"
    assert analysis.table(data), "a table to go with it"


def bars(fig) -> list[Rectangle]:  # type: ignore[no-untyped-def]
    return [p for p in fig.axes[0].patches if isinstance(p, Rectangle)]


def test_the_stacked_bars_are_the_points_table() -> None:
    inputs = inputs_for("points")
    data = run(ANALYSES["points"], inputs)
    drawn = bars(ANALYSES["points"].plot(data))
    expected = [data["points"][t][c] for c in data["controllers"] for t in data["tasks"]]
    assert [b.get_height() for b in drawn] == pytest.approx(expected)
    # stacked: the top of each task's bar is its number of participants
    tops = {}
    for b in drawn:
        tops[round(b.get_x(), 6)] = max(tops.get(round(b.get_x(), 6), 0.0), b.get_y() + b.get_height())
    assert sorted(tops.values()) == sorted(float(n) for n in data["participants"].values())
    colours = [to_hex(b.get_facecolor()) for b in drawn[:: len(data["tasks"])]]
    assert colours == [controller_color(c) for c in data["controllers"]]


def test_the_heatmaps_are_the_distributions() -> None:
    data = run(ANALYSES["preferences"], inputs_for("preferences"))
    fig = ANALYSES["preferences"].plot(data)
    for ax, group in zip(fig.axes, data["groups"].values(), strict=False):
        image = np.asarray(ax.images[0].get_array())
        expected = [[p["distribution"][c] for c in group["controllers"]] for p in group["participants"]]
        assert image[:-1] == pytest.approx(np.array(expected))
        assert image[-1] == pytest.approx([group["mean"][c] for c in group["controllers"]])


def test_the_exo_table_is_bold_where_preferred_and_shaded_by_normalized_score() -> None:
    data = run(ANALYSES["exo_table"], inputs_for("exo_table"))
    fig = ANALYSES["exo_table"].plot(data)
    ax = fig.axes[0]
    bold = sorted(t.get_text() for t in ax.texts if t.get_fontweight() == "bold")
    expected = sorted(
        f"{c['controller']} {c['score']:g}" for r in data["rows"] for c in r["cells"] if c["preferred"]
    )
    assert bold == expected == ["mlp 6", "quadrant 7", "vector 3", "vector 4"]
    faces = [to_hex(p.get_facecolor()) for p in ax.patches if isinstance(p, Rectangle)]
    first = data["rows"][0]["cells"][0]
    assert faces[0] == shade(controller_color(first["controller"]), first["normalized"])


def test_error_bars_and_counts_are_the_tables() -> None:
    inputs = inputs_for("normalized_scores")
    data = run(ANALYSES["normalized_scores"], inputs)
    heights = [b.get_height() for b in bars(ANALYSES["normalized_scores"].plot(data))]
    assert heights == pytest.approx([data["overall"][c]["mean"] for c in data["controllers"]])
    data = run(ANALYSES["order_effects"], inputs)
    widths = [b.get_width() for b in bars(ANALYSES["order_effects"].plot(data))]
    scopes = [*data["tasks"].values(), *data["groups"].values()]
    assert widths == [s[k] for k in ("first", "no_preference", "second") for s in scopes]
    data = run(ANALYSES["strengths"], inputs)
    ax = ANALYSES["strengths"].plot(data).axes[0]
    controllers = data["scopes"]["exo"]["controllers"].values()
    markers = [float(line.get_ydata()[0]) for line in ax.lines if line.get_marker() == "o"]
    assert markers == pytest.approx([v["strength"] for v in controllers])
    intervals = [sorted(segment[:, 1]) for lines in ax.collections for segment in lines.get_segments()]
    assert intervals == [pytest.approx([v["ci_low"], v["ci_high"]]) for v in controllers]


def test_an_interval_beside_its_estimate_is_still_drawn() -> None:
    """With two or three participants a percentile interval can miss the estimate (seen in a run)."""
    data = run(ANALYSES["strengths"], inputs_for("strengths"))
    quadrant = data["scopes"]["exo"]["controllers"]["quadrant"]
    quadrant["ci_low"], quadrant["ci_high"] = quadrant["strength"] + 0.1, quadrant["strength"] + 0.5
    segment = ANALYSES["strengths"].plot(data).axes[0].collections[0].get_segments()[0]
    assert sorted(segment[:, 1]) == pytest.approx([quadrant["ci_low"], quadrant["ci_high"]])
