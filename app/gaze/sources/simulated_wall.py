"""The simulated participant of the symbol wall: it searches the wall with its eyes for the requested
symbol while the brace (not the participant) moves the head, so a simulated exo trial needs nobody.

The eyes are the synthetic participant's (`OnlineParticipant`, the live VR source's model): its
saccades, latencies, fixational drift, tracker noise and bias, blinks, vergence, the VOR and the
oculomotor range, beyond which the eyes rest at its edge, looking towards the target, while the
gaze-driven controller turns the head. On top of it sits a visual-search policy, told to the model
through which symbol is eligible to look at:

- guided search (Wolfe 1994): the next symbol to inspect is drawn among those not yet inspected for
  this request, nearer ones preferred (`SCAN_SCALE`) and those of the requested colour, which
  stands out in the periphery, `COLOUR_GUIDANCE` times more;
- a fixation lasts a short inspection plus the model's saccade latency (150-250 ms): ~250 ms;
- the target is recognised when it is fixated, except with `miss_probability` (then the search
  goes on, and comes back to it on a later pass); once recognised the gaze stays on it until the
  next request;
- a symbol the eyes cannot reach (out of the eye's range for the head's current pose) and so not
  fixated within `REACH_TIMEOUT_S` is given up until the next pass.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from app.gaze.sources.base import GazeSample
from app.gaze.synthetic.model import ParticipantParams, draw_params
from app.gaze.synthetic.online import OnlineParticipant
from app.geometry import DEFAULT_HEAD_ORIGIN, head_axes, pitch_yaw
from app.tasks.symbol_wall import WallLayout

SCAN_SCALE = math.radians(15.0)  # nearer symbols are preferred: weight exp(-angle / SCAN_SCALE)
COLOUR_GUIDANCE = 20.0  # weight of a symbol of the requested colour against any other, at equal distance
MISS_PROBABILITY = 0.1  # chance that a fixated target is not recognised
INSPECT_S = (0.03, 0.09)  # inspection before the next saccade is planned; the latency comes on top
FOVEA = math.radians(2.5)  # a symbol is fixated when the planned gaze lands this close to its centre
REACH = 0.95  # ... and the eye can get there: inside this fraction of its oculomotor range
REACH_TIMEOUT_S = 2.0  # a symbol not fixated this long after it was chosen is given up for this pass


class SimulatedWallSearcher:
    """Closed-loop source for the symbol wall: `begin` each trial, `observe_wall` each tick, `latest`.

    Args:
        seed: the participant (drawn once, the same person in every trial) and its behaviour.
        params: the participant instead of a drawn one. Its head sits at `DEFAULT_HEAD_ORIGIN` (the
            brace holds it there) and it makes no exploratory looks (the search policy decides).
        miss_probability: chance that a fixated target goes unrecognised.
        clock: stamps the samples; the local monotonic clock, as every live source.
    """

    def __init__(
        self,
        seed: int = 0,
        *,
        params: ParticipantParams | None = None,
        miss_probability: float = MISS_PROBABILITY,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not 0.0 <= miss_probability < 1.0:
            raise ValueError(f"miss_probability must be in [0, 1), got {miss_probability}")
        drawn = params or draw_params(np.random.default_rng(seed))
        self.params = replace(drawn, head_height=float(DEFAULT_HEAD_ORIGIN[1]), explore_probability=0.0)
        self.seed = seed
        self.miss_probability = miss_probability
        self._clock = clock
        self.participant = OnlineParticipant(self.params, seed=seed)
        self._trials = 0
        self._start(seed)

    def begin(self, seed: int) -> None:
        """A new trial: fresh behaviour (seeded from the source's seed and the trial's)."""
        self._trials += 1
        self._start(self.seed * 1_000_003 + seed + self._trials)

    def _start(self, trial_seed: int) -> None:
        self.participant.reset(trial_seed)
        self._rng = np.random.default_rng([trial_seed, 1])  # the policy's own stream
        self._t0: float | None = None
        self._sample: GazeSample | None = None
        self._layout: WallLayout | None = None
        self._request = -1
        self._aim = -1
        self._aimed_at = 0.0  # model time the aim was chosen
        self._fixated_at: float | None = None  # model time the eyes landed on the aim
        self._inspect = 0.0
        self._recognised = False
        self._inspected = np.zeros(0, dtype=bool)

    @property
    def aim(self) -> int:
        """The symbol the searcher is looking at or trying to reach (-1 before the first tick)."""
        return self._aim

    def observe_wall(self, t: float, layout: WallLayout, request: int, head_forward: np.ndarray) -> None:
        """The wall, the current request (-1: none) and the head's forward (world) at task time t (s)."""
        if self._t0 is None:
            self._t0 = t - 1e-3  # the model's times must be positive and increasing
        if layout is not self._layout:
            self._set_layout(layout)
        if request != self._request:  # a new request: search afresh
            self._request, self._recognised = request, False
            self._inspected[:] = False
        now = t - self._t0
        if self._aim < 0:
            self._choose(now, pitch_yaw(np.asarray(head_forward, dtype=np.float64)))
        eligible = np.zeros(self._angles.shape[0], dtype=bool)
        eligible[self._aim] = True
        who = self.participant
        left, right = who.sample(now, layout.positions, head_forward, eligible=eligible)
        assert who.last is not None
        # A closed eye is an exact zero vector, an open one a unit vector: the validity is the model's.
        valid_l, valid_r = bool(who.last.valid_left[0]), bool(who.last.valid_right[0])
        self._sample = GazeSample(self._clock(), left, right, valid_l, valid_r)
        self._search(now, who.last.gaze[0], int(who.last.attended[0]), head_forward)

    def latest(self) -> GazeSample | None:
        return self._sample

    def close(self) -> None:
        pass

    # --- the search policy ----------------------------------------------------------------------

    def _set_layout(self, layout: WallLayout) -> None:
        self._layout = layout
        self._angles = pitch_yaw(layout.positions - DEFAULT_HEAD_ORIGIN)  # (48, 2) world [pitch, yaw]
        self._colours = np.array(layout.colours)
        self._inspected = np.zeros(len(layout.colours), dtype=bool)
        self._everything = np.ones(len(layout.colours), dtype=bool)
        self._aim = -1

    def _search(self, now: float, gaze: np.ndarray, attended: int, head_forward: np.ndarray) -> None:
        """Advance the policy after the eyes' sample at model time `now` (planned world gaze [pitch, yaw])."""
        aim = self._aim
        off = math.hypot(*(gaze - self._angles[aim]).tolist())
        on_aim = attended == aim and off <= FOVEA and self._reachable(aim, head_forward)
        if not on_aim:
            self._fixated_at = None
            if not self._recognised and now - self._aimed_at > REACH_TIMEOUT_S:
                self._inspected[aim] = True  # out of reach for now: on with the search
                self._choose(now, gaze)
            return
        if self._fixated_at is None:
            self._fixated_at = now
            self._inspect = float(self._rng.uniform(*INSPECT_S))
        if self._recognised or now - self._fixated_at < self._inspect:
            return
        if aim == self._request and self._rng.random() >= self.miss_probability:
            self._recognised = True  # found it: the gaze stays
            return
        self._inspected[aim] = True
        self._choose(now, gaze)

    def _choose(self, now: float, gaze: np.ndarray) -> None:
        """Pick the next symbol to inspect: guided by the request's colour, nearer ones preferred."""
        like = self._colours == self._colours[self._request] if self._request >= 0 else self._everything
        if not (like & ~self._inspected).any():  # every candidate inspected (the target missed): again,
            self._inspected[:] = False
            if self._aim >= 0:
                self._inspected[self._aim] = True  # but not straight back to the symbol just seen
        fresh = ~self._inspected
        off = np.hypot(*(self._angles - gaze).T)
        weight = np.exp(-(off - off[fresh].min()) / SCAN_SCALE)
        weight *= np.where(like, COLOUR_GUIDANCE, 1.0)
        weight = np.where(fresh, weight, 0.0)
        self._aim = int(self._rng.choice(weight.shape[0], p=weight / weight.sum()))
        self._aimed_at = now
        self._fixated_at = None

    def _reachable(self, index: int, head_forward: np.ndarray) -> bool:
        """Can the eyes look at symbol `index` from the head's pose: its eye-in-head direction inside
        `REACH` of the participant's oculomotor range (the ellipse the model limits the eyes to)?"""
        assert self._layout is not None
        axes = head_axes(*np.asarray(head_forward, dtype=np.float64).tolist())
        (rx, ry, rz), (ux, uy, uz), (fx, fy, fz) = axes or ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        dx, dy, dz = (self._layout.positions[index] - DEFAULT_HEAD_ORIGIN).tolist()
        hx, hy, hz = rx * dx + ry * dy + rz * dz, ux * dx + uy * dy + uz * dz, fx * dx + fy * dy + fz * dz
        pitch, yaw = math.atan2(hy, hz), math.atan2(hx, hz)
        p = self.params
        vertical = p.eye_range_up if pitch > 0 else p.eye_range_down
        return math.hypot(pitch / vertical, yaw / p.eye_range_yaw) <= REACH
