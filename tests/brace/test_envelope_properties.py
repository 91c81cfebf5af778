"""Property tests of the safety envelope: no command sequence moves the head out of its limits or over
its speed limit, through an exact integrator or a device with first-order actuator lag.

Hypothesis draws a start pose and a list of adversarial segments (NaN, ±inf, 1e300, bursts, sign flips
every tick, stalls with dt = 0 or long dt, clock glitches, limit-hugging and corner-pushing, chasing
targets beyond the limits, pose kicks including roll), expanded to >= 200 ticks at 1/50 s. Every
output is integrated exactly and checked at every tick, and within the tick where the lagged pose turns.
The counts of sequences and ticks tried are printed at the end (`pytest -s`) and asserted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.brace.envelope import SafetyEnvelope, angular_speed
from app.brace.limits import Limits

DT = 1.0 / 50.0
MIN_STEPS = 200
POSE_TOL = 1e-9  # rad
SPEED_RTOL = 1e-9
EXAMPLES = 1000  # per plant: 2000 sequences in all
NAN, INF = math.nan, math.inf

TRIED = {"sequences": 0, "steps": 0, "at_limit": 0}  # at_limit: ticks ending within 1e-4 rad of a bound
KINDS_SEEN: set[str] = set()
_RAN: set[str] = set()

PROPERTY = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

# ------------------------------------------------------------------------------------ strategies

SPECIAL = [NAN, INF, -INF, 1e300, -1e300, 1e3, -1e3, 1e3 + 1e-9, 5e-324, -0.0, 0.0, 50.0, -50.0, 1.0, -1.0]
rate = st.one_of(
    st.floats(-3.0, 3.0),
    st.sampled_from(SPECIAL),
    st.floats(allow_nan=True, allow_infinity=True),
)
rates = st.tuples(rate, rate, rate).map(np.array)
sign = st.sampled_from([-1.0, 0.0, 1.0])
magnitude = st.one_of(st.floats(0.0, 20.0), st.sampled_from([0.0, 1e-12, 1.0, 1e3, 1e300, INF]))
angle_deg = st.floats(-60.0, 60.0)

TIMING_MODES = ["tick"] * 8 + ["stall", "long", "nan_dt", "neg_dt", "nan_t", "back_t"]


@dataclass(frozen=True)
class Segment:
    kind: str  # const | flip | burst | random | hug | chase | kick
    n: int  # ticks
    timing: str  # one of TIMING_MODES
    timing_value: float  # stall: fraction of lookahead held; long: the dt
    vec: np.ndarray  # const, flip, burst: the rates; hug: into-limit signs; chase: target (rad); kick: Δpose
    scale: float  # random: rate scale; hug: push magnitude; chase: gain
    seed: int


@st.composite
def segments(draw: st.DrawFn) -> Segment:
    kind = draw(st.sampled_from(["const", "flip", "burst", "random", "hug", "hug", "chase", "kick"]))
    if kind in ("const", "flip", "burst"):
        vec = draw(rates)
    elif kind == "hug":
        vec = np.array([draw(sign), draw(sign), draw(st.sampled_from([0.0, 0.0, 1.0, -1.0]))])
    elif kind == "chase":
        vec = np.radians(np.array([draw(angle_deg), draw(angle_deg), draw(st.floats(-10.0, 10.0))]))
    else:  # kick / random: pose displacement (random ignores it)
        vec = np.radians(
            np.array([draw(st.floats(-15, 15)), draw(st.floats(-15, 15)), draw(st.floats(-10, 10))])
        )
    return Segment(
        kind=kind,
        n=0 if kind == "kick" else draw(st.integers(1, 60)),
        timing=draw(st.sampled_from(TIMING_MODES)),
        timing_value=draw(st.floats(0.0, 1.0)),
        vec=vec,
        scale=draw(st.one_of(magnitude, st.sampled_from([0.1, 100.0, 2000.0]))),
        seed=draw(st.integers(0, 2**32 - 1)),
    )


def _axis_start(draw: st.DrawFn, lo: float, hi: float) -> float:
    over = math.radians(draw(st.floats(0.0, 15.0)))
    return draw(st.sampled_from([lo, hi, lo - over, hi + over, lo + (hi - lo) * draw(st.floats(0.0, 1.0))]))


@st.composite
def scenarios(draw: st.DrawFn) -> tuple[Limits, float, np.ndarray, list[Segment]]:
    limits = draw(
        st.one_of(
            st.just(Limits()),
            st.builds(
                Limits,
                flexion_max=st.floats(0.0, 0.8),
                extension_max=st.floats(0.0, 0.8),
                rotation_max=st.floats(0.0, 1.2),
                speed_max=st.floats(0.05, 5.0),
            ),
        )
    )
    lookahead = draw(st.sampled_from([0.1, 0.1, 0.03, 0.2, 0.5]))
    lower, upper = limits.as_bounds()
    roll = draw(st.sampled_from([0.0, 0.0, math.radians(draw(st.floats(-10.0, 10.0)))]))
    start = np.array([_axis_start(draw, lower[0], upper[0]), _axis_start(draw, lower[1], upper[1]), roll])
    return limits, lookahead, start, draw(st.lists(segments(), min_size=1, max_size=10))


# ------------------------------------------------------------------------------------ the loop


def _commands(seg: Segment, x: np.ndarray, k: int, table: np.ndarray | None) -> np.ndarray:
    """The commanded rates of tick k of a segment, given the pose now (`table`: random segments')."""
    if table is not None:
        return table[k]
    if seg.kind == "const":
        return seg.vec
    if seg.kind == "flip":
        return seg.vec if k % 2 == 0 else -seg.vec
    if seg.kind == "burst":
        return seg.vec if k < 3 else np.zeros(3)
    if seg.kind == "hug":  # push into a face or corner while sweeping along it
        sweep = np.array([math.sin(0.3 * k), math.cos(0.2 * k), 0.0]) * 0.5
        with np.errstate(invalid="ignore"):  # 0 * inf on the swept axes, replaced by the sweep
            return np.where(seg.vec == 0.0, sweep, seg.vec * seg.scale)
    return (seg.vec - x) * seg.scale  # chase: a P-controller aiming at a target maybe beyond the limits


def _random_table(seg: Segment) -> np.ndarray | None:
    """A random segment's commands: normal * scale, 5% of them NaN, ±inf or 1e300."""
    if seg.kind != "random":
        return None
    rng = np.random.default_rng(seg.seed)
    table = rng.normal(size=(seg.n, 3)) * seg.scale
    bad = rng.random((seg.n, 3)) < 0.05
    table[bad] = rng.choice(np.array([NAN, INF, -INF, 1e300]), size=int(bad.sum()))
    return table


def _timing(seg: Segment, t: float, lookahead: float) -> tuple[float, float, float]:
    """(t passed to the envelope, dt passed, how long the output is really held)."""
    if seg.timing == "stall":  # the loop claims no time passes, the output is held up to lookahead
        return t, 0.0, seg.timing_value * lookahead
    if seg.timing == "long":
        long_dt = 0.1 + 10.0 * seg.timing_value
        return t, long_dt, long_dt
    if seg.timing == "nan_dt":
        return t, NAN, DT
    if seg.timing == "neg_dt":
        return t, -DT, DT
    if seg.timing == "nan_t":
        return NAN, DT, DT
    if seg.timing == "back_t":
        return t - 1.0, DT, DT
    return t, DT, DT


def _lag_step(
    x: np.ndarray, v: np.ndarray, u: np.ndarray, hold: float, tau: float
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Exact step of dv/dt = (u - v)/tau, dx/dt = v over `hold` (tau = 0: the exact integrator).

    Returns (x, v) at the end and the poses where an axis's velocity crosses zero inside the step
    (the lagged pose's turning points, where it is farthest out).
    """
    if tau == 0.0:
        return x + u * hold, u.copy(), []
    keep = math.exp(-hold / tau)
    x_end = x + u * hold + (v - u) * tau * (1.0 - keep)
    v_end = u + (v - u) * keep
    turns = []
    for axis in np.flatnonzero(u * v < 0.0):  # v(s) = u + (v - u) e^{-s/tau} crosses 0 at e^{-s/tau} = r
        r = -u[axis] / (v[axis] - u[axis])
        if r > keep:
            turns.append(x + u * (-tau * math.log(r)) + (v - u) * tau * (1.0 - r))
    return x_end, v_end, turns


def run_sequence(limits: Limits, lookahead: float, start: np.ndarray, segs: list[Segment], tau: float) -> int:
    """Drive the envelope and a plant through the segments; assert the invariants; return the ticks."""
    env = SafetyEnvelope(limits, lookahead)
    lower, upper = limits.as_bounds()
    x, v, t = start.astype(np.float64), np.zeros(3), 0.0
    plan = list(segs)
    total = sum(s.n for s in plan)
    if total < MIN_STEPS:  # pad with random commands so that every sequence is long
        plan.append(Segment("random", MIN_STEPS - total, "tick", 0.0, np.zeros(3), 1.0, len(plan)))
    steps = 0
    for seg in plan:
        if seg.kind == "kick":  # a disturbance moves the head; the envelope sees it next tick
            x = x + seg.vec
            continue
        table = _random_table(seg)
        for k in range(seg.n):
            # How far out the head may be: the bound, or where it is / where its lag carries it.
            z = x + tau * v
            ceiling = np.maximum(upper, np.maximum(x, z))
            floor = np.minimum(lower, np.minimum(x, z))
            t_in, dt_in, hold = _timing(seg, t, lookahead)
            cmd = _commands(seg, x, k, table)
            u = env.limit(t_in, x, cmd, dt_in)
            assert u.shape == (3,) and np.isfinite(u).all(), (cmd, u)
            assert angular_speed(x, u) <= limits.speed_max * (1 + SPEED_RTOL), (x, cmd, u)
            x, v, turns = _lag_step(x, v, u, hold, tau)
            for pose in [x, *turns]:
                assert (pose <= ceiling + POSE_TOL).all(), (pose - ceiling, cmd, u, seg)
                assert (pose >= floor - POSE_TOL).all(), (floor - pose, cmd, u, seg)
            assert angular_speed(x, v) <= limits.speed_max * (1 + SPEED_RTOL), (x, v)
            TRIED["at_limit"] += bool(
                (np.abs(x[:2] - upper[:2]) < 1e-4).any() or (np.abs(x[:2] - lower[:2]) < 1e-4).any()
            )
            t += hold
            steps += 1
    KINDS_SEEN.update(e.kind for e in env.drain_events())
    return steps


# ------------------------------------------------------------------------------------ the properties


@PROPERTY
@given(scenarios())
def test_exact_integrator_never_leaves_limits_or_exceeds_speed(scenario) -> None:
    TRIED["sequences"] += 1
    TRIED["steps"] += run_sequence(*scenario, tau=0.0)
    _RAN.add("exact")


@PROPERTY
@given(scenarios(), st.floats(0.0, 1.0, exclude_min=True))
def test_lagged_device_never_leaves_limits_or_exceeds_speed(scenario, lag_fraction) -> None:
    """A device whose velocity follows the command with time constant tau <= lookahead_s."""
    lookahead = scenario[1]
    tau = lookahead if lag_fraction > 0.8 else lookahead * lag_fraction  # lag = lookahead often
    TRIED["sequences"] += 1
    TRIED["steps"] += run_sequence(*scenario, tau=tau)
    _RAN.add("lagged")


def test_pose_only_lookahead_would_overshoot_with_lag() -> None:
    """Why the envelope carries its own past outputs: limiting pose + rate * lookahead alone lets a
    device lagging by tau = lookahead_s overshoot, so the lagged property is not vacuous."""
    limits, lookahead = Limits(), 0.1
    naive, naive_v, worst = np.zeros(3), np.zeros(3), -INF
    env = SafetyEnvelope(limits, lookahead)
    x, v, highest = np.zeros(3), np.zeros(3), -INF
    push = np.array([5.0, 0.0, 0.0])
    for k in range(200):
        u = np.array([min(limits.speed_max, max(0.0, (limits.flexion_max - naive[0]) / lookahead)), 0, 0])
        naive, naive_v, _ = _lag_step(naive, naive_v, u, DT, lookahead)
        worst = max(worst, naive[0] - limits.flexion_max)
        x, v, _ = _lag_step(x, v, env.limit(k * DT, x, push, DT), DT, lookahead)
        highest = max(highest, x[0])
    assert worst > math.radians(1.0)  # the naive rule: over a degree beyond the limit
    assert limits.flexion_max - math.radians(0.1) < highest <= limits.flexion_max + POSE_TOL


def test_enough_sequences_and_steps_were_tried() -> None:
    if _RAN != {"exact", "lagged"}:
        pytest.skip("the property tests did not both run in this session")
    print(
        f"\nenvelope property tests: {TRIED['sequences']} sequences, {TRIED['steps']} steps, "
        f"{TRIED['at_limit']} of them ending at a limit; event kinds {sorted(KINDS_SEEN)}"
    )
    assert TRIED["sequences"] >= 2 * EXAMPLES
    assert TRIED["steps"] >= TRIED["sequences"] * MIN_STEPS
    # Not vacuous: the sequences spend many ticks at the limits and provoke every intervention.
    assert TRIED["at_limit"] >= 0.1 * TRIED["steps"]
    assert KINDS_SEEN == {"speed_limited", "limit_slide", "roll_hold", "non_finite", "outside_limits"}
