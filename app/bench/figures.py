"""One measured figure of a benchmark section and the table printed from many."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Figure:
    """A measured value, optionally against a baseline measured in the same process and a target."""

    section: str
    name: str
    value: float
    unit: str
    baseline: float | None = None  # the naive path's value, same unit
    target: str | None = None  # human-readable target, e.g. ">= 30x"
    met: bool | None = None

    @property
    def ratio(self) -> float | None:
        if self.baseline in (None, 0) or self.value == 0:
            return None
        return self.value / self.baseline

    def as_dict(self) -> dict[str, object]:
        return asdict(self) | {"ratio": self.ratio}


def format_table(figures: list[Figure]) -> str:
    """Aligned plain-text table for the terminal."""
    head = ("section", "figure", "value", "unit", "baseline", "ratio", "target", "met")
    rows = [head]
    for f in figures:
        rows.append(
            (
                f.section,
                f.name,
                f"{f.value:.4g}",
                f.unit,
                "" if f.baseline is None else f"{f.baseline:.4g}",
                "" if f.ratio is None else f"{f.ratio:.3g}x",
                f.target or "",
                {None: "", True: "yes", False: "NO"}[f.met],
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
