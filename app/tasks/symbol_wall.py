"""The exo layer's symbol-wall search: 48 coloured symbols on a wall, one request at a time, for 90 s.

Every pair of the shapes X + \\ / < > | - and the colours blue, yellow, pink, orange, green, silver
appears once on a flat wall in front of the participant (6 rows x 8 columns, the arrangement drawn
from the trial's seed). The participant is asked for one symbol at a time; a find is counted by the
experimenter's button (real trials) or by a dwell of the gaze on the requested symbol (simulated
trials). The score is the number found.

Geometry (world frame: x right, y up, z forward, metres; seen from `DEFAULT_HEAD_ORIGIN`). The wall
is the plane z = 2 m, and the outer edges of the outer columns sit at x = ±2 m: the wall spans
exactly 90° of yaw (±45°). Symbols are 0.2 m squares (5.7° straight ahead, ~4° at the sides).
Row centres run from +10° to -25° of pitch, below eye level, because the brace lets the head flex
25° but extend only 3°. With the brace's limits (rotation ±30°, flexion -3°..+25°) every symbol
centre can be brought within ~15° of the head's forward (the outermost columns, 43.5° off centre,
need ~14° of eye yaw with the head at 30°), well inside the eye's ~30° comfortable range, so
every symbol is findable with a gaze-driven controller; with the head still, the outermost
columns are out of the eye's reach.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from app.geometry import DEFAULT_HEAD_ORIGIN

SHAPES = ("X", "+", "\\", "/", "<", ">", "|", "-")
COLOURS: dict[str, tuple[float, float, float]] = {  # RGB 0..1, apart enough to name at a glance
    "blue": (0.10, 0.35, 1.00),
    "yellow": (1.00, 0.90, 0.00),
    "pink": (1.00, 0.45, 0.75),
    "orange": (1.00, 0.50, 0.00),
    "green": (0.00, 0.75, 0.20),
    "silver": (0.75, 0.75, 0.78),
}
ROWS, COLUMNS = 6, 8
WALL_DISTANCE = 2.0  # m from the head origin to the wall plane (z)
SYMBOL_SIZE = 0.2  # m, a symbol's square edge
TOP_PITCH = math.radians(10.0)  # pitch of the top row's centres, seen from the head origin
BOTTOM_PITCH = math.radians(-25.0)  # and of the bottom row's
_NONE = -1


@dataclass(frozen=True)
class WallLayout:
    """Where each of the 48 symbols is: index i is the pair (shapes[i], colours[i]) at positions[i]."""

    shapes: tuple[str, ...]  # 48
    colours: tuple[str, ...]  # 48 colour names (keys of COLOURS)
    positions: np.ndarray  # (48, 3) world centres, on the plane z = distance
    size: float  # symbol edge, m
    distance: float  # wall distance from the head origin, m

    def __post_init__(self) -> None:
        n = len(SHAPES) * len(COLOURS)
        if len(self.shapes) != n or len(self.colours) != n or self.positions.shape != (n, 3):
            raise ValueError(f"a wall has {n} symbols with (shape, colour, position) each")
        if not np.allclose(self.positions[:, 2], self.distance):
            raise ValueError("every symbol lies on the wall plane z = distance")  # `wall_hit` relies on it

    def text(self, index: int) -> str:
        """The request as the experimenter reads it, e.g. "pink <"."""
        return f"{self.colours[index]} {self.shapes[index]}"


def _streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent generators for the arrangement and the request order of one seed."""
    a, b = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(a), np.random.default_rng(b)


def wall_layout(seed: int) -> WallLayout:
    """The 48 symbols on the 6 x 8 grid (see the module docstring), shuffled by `seed`."""
    half = WALL_DISTANCE  # the wall's half width: its edges at x = ±z, i.e. at ±45° of yaw
    xs = np.linspace(-half + SYMBOL_SIZE / 2, half - SYMBOL_SIZE / 2, COLUMNS)
    ys = DEFAULT_HEAD_ORIGIN[1] + WALL_DISTANCE * np.tan(np.linspace(TOP_PITCH, BOTTOM_PITCH, ROWS))
    cells = np.array([(x, y, WALL_DISTANCE) for y in ys for x in xs])  # row-major, top row first
    cells.setflags(write=False)  # one layout is shared by the task, the searcher and the views
    pairs = [(shape, colour) for shape in SHAPES for colour in COLOURS]
    order = _streams(seed)[0].permutation(len(pairs))
    return WallLayout(
        shapes=tuple(pairs[i][0] for i in order),
        colours=tuple(pairs[i][1] for i in order),
        positions=cells,
        size=SYMBOL_SIZE,
        distance=WALL_DISTANCE,
    )


def wall_hit(layout: WallLayout, origin: np.ndarray, direction: np.ndarray) -> int:
    """Index of the symbol whose square (on the wall plane, edges included) the ray meets, or -1.

    The squares share one plane and do not overlap, so the ray's one crossing of the plane decides
    (~8x cheaper a tick than a zero-depth box test of every square with `ray_box_distance`). Only
    forward crossings count; a zero or non-finite direction hits nothing.
    """
    ox, oy, oz = np.asarray(origin, dtype=np.float64).tolist()
    dx, dy, dz = np.asarray(direction, dtype=np.float64).tolist()
    if not (dz > 0.0 and math.isfinite(dx) and math.isfinite(dy) and math.isfinite(dz)):
        return _NONE  # along the wall, away from it, eyes closed or broken input
    along = (layout.distance - oz) / dz
    if along < 0.0:
        return _NONE  # the wall is behind the ray's origin
    half = 0.5 * layout.size
    px, py = ox + along * dx, oy + along * dy
    centres = layout.positions
    inside = np.flatnonzero((np.abs(centres[:, 0] - px) <= half) & (np.abs(centres[:, 1] - py) <= half))
    return int(inside[0]) if inside.size else _NONE


@dataclass(frozen=True)
class WallState:
    """One tick of the task for the views and the record."""

    time: float  # seconds since the trial started
    request: int  # index of the requested symbol, -1 once every symbol was found
    request_text: str  # e.g. "pink <" ("" with no request)
    looked_at: int  # index of the symbol the gaze is on, -1 for none
    found: int  # symbols found so far (the exo layer's name for the score)
    score: int  # = found
    total: int  # requests shown so far (the current one included)


class SymbolWall:
    """One trial: `step` every tick with the gaze ray; `found()` when the experimenter presses it.

    Each symbol is requested at most once, in an order drawn from the seed; the next request comes
    only after a find. With `dwell_s`, gaze resting on the requested symbol for that long counts as
    a find (simulated trials); without it only `found()` counts.
    """

    name = "symbol_wall"

    def __init__(self, seed: int, *, dwell_s: float | None = None) -> None:
        if dwell_s is not None and not dwell_s > 0.0:
            raise ValueError(f"dwell_s must be a positive number of seconds or None, got {dwell_s}")
        self.layout = wall_layout(seed)
        self.dwell_s = dwell_s
        self._order = [int(i) for i in _streams(seed)[1].permutation(len(self.layout.shapes))]
        self.time = 0.0
        self.score = 0
        self.total = 1
        self.request = self._order[0]
        self.looked_at = _NONE
        self._dwell = 0.0  # seconds the gaze has rested on the current request
        # found() arrives from the API's thread while step() runs on the loop's: a find must be
        # counted once and move the request on exactly once.
        self._lock = threading.Lock()

    def step(self, dt: float, gaze_origin: np.ndarray, gaze_dir: np.ndarray | None) -> None:
        """Advance `dt` seconds with this tick's world gaze ray (None or zero: eyes closed)."""
        if not dt >= 0.0:
            raise ValueError(f"dt must be a non-negative number of seconds, got {dt}")
        hit = _NONE if gaze_dir is None else wall_hit(self.layout, gaze_origin, gaze_dir)
        with self._lock:
            self.time += dt
            self.looked_at = hit
            if self.dwell_s is None or hit == _NONE or hit != self.request:
                self._dwell = 0.0
                return
            self._dwell += dt
            if self._dwell >= self.dwell_s - 1e-9:  # 25 ticks of 1/50 s make 0.5 s despite rounding
                self._next()

    def found(self) -> bool:
        """The experimenter's button: count the current request as found and show the next one.

        Returns False (and counts nothing) when every symbol has already been found.
        """
        with self._lock:
            if self.request == _NONE:
                return False
            self._next()
            return True

    def state(self) -> WallState:
        with self._lock:
            request = self.request
            return WallState(
                time=self.time,
                request=request,
                request_text="" if request == _NONE else self.layout.text(request),
                looked_at=self.looked_at,
                found=self.score,
                score=self.score,
                total=self.total,
            )

    def _next(self) -> None:
        """Count the current request and move on to the next one (call with the lock held)."""
        self.score += 1
        self._dwell = 0.0
        if self.score < len(self._order):
            self.request = self._order[self.score]
            self.total += 1
        else:
            self.request = _NONE
