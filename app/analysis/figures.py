"""Shared figure helpers: controller colours, a new figure on the Agg canvas, PNG and SVG bytes.

Figures are built on `matplotlib.figure.Figure` with an Agg canvas, never through pyplot: pyplot keeps
global state, and the server renders figures from several request threads at once.
"""

from __future__ import annotations

import hashlib
import io
from collections.abc import Sequence

import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_hex, to_rgb
from matplotlib.figure import Figure

FORMATS: dict[str, str] = {"png": "image/png", "svg": "image/svg+xml"}

# The paper's four controller families keep their colour in every figure, whatever the pool.
_PALETTE = matplotlib.colormaps["tab10"].colors
_FIXED = {"quadrant": 0, "vector": 1, "mlp": 2, "lstm": 3}


def controller_color(name: str) -> str:
    """A stable hex colour per controller name: the same in every figure and study."""
    if name in _FIXED:
        index = _FIXED[name]
    else:
        digest = int.from_bytes(hashlib.sha256(name.encode()).digest()[:4], "big")
        index = len(_FIXED) + digest % (len(_PALETTE) - len(_FIXED))
    return to_hex(_PALETTE[index])


def shade(color: str, level: float) -> str:
    """`color` blended towards white: level 1 is the full colour, 0 a light tint (never pure white)."""
    level = min(max(level, 0.0), 1.0)
    weight = 0.15 + 0.85 * level
    return to_hex(tuple(weight * c + (1 - weight) * 1.0 for c in to_rgb(color)))


def new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def render(fig: Figure, fmt: str) -> bytes:
    """The figure as PNG or SVG bytes (SVG without a date, so identical data give identical files)."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown figure format {fmt!r}; expected one of {sorted(FORMATS)}")
    buffer = io.BytesIO()
    metadata = {"Date": None} if fmt == "svg" else {"Software": None}
    with matplotlib.rc_context({"svg.hashsalt": "neckstudy"}):
        fig.savefig(buffer, format=fmt, metadata=metadata)
    return buffer.getvalue()


def wrap_labels(names: Sequence[str]) -> list[str]:
    """Task names broken at underscores so that tick labels fit under narrow bars."""
    return [name.replace("_", "\n") for name in names]
