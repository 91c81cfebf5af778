"""The safety envelope's rules one by one: the true angular speed, sliding along limits, inward motion,
the speed clamp, the roll hold, non-finite input, the look-ahead with a lagging device, event onsets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.brace.envelope import EPISODE_GAP_S, SafetyEnvelope, angular_speed
from app.brace.kinematics import head_matrix
from app.brace.limits import Limits, inside

DT = 1.0 / 50.0
LIMITS = Limits()
LOWER, UPPER = LIMITS.as_bounds()
NAN, INF = math.nan, math.inf

# (axis, side, outward sign): the four faces of the box.
FACES = [(0, "upper", 1.0), (0, "lower", -1.0), (1, "upper", 1.0), (1, "lower", -1.0)]


def at_face(axis: int, side: str) -> np.ndarray:
    pose = np.array([0.1, 0.1, 0.0])
    pose[axis] = UPPER[axis] if side == "upper" else LOWER[axis]
    return pose


def lag_step(x: np.ndarray, v: np.ndarray, u: np.ndarray, hold: float, tau: float) -> tuple:
    """Exact step of a device whose velocity follows the command with time constant tau."""
    keep = math.exp(-hold / tau)
    return x + u * hold + (v - u) * tau * (1.0 - keep), u + (v - u) * keep


# ------------------------------------------------------------------------------------ limits


def test_default_limits_are_the_issues_in_degrees() -> None:
    np.testing.assert_allclose(np.degrees(LOWER), [-3.0, -30.0, 0.0])
    np.testing.assert_allclose(np.degrees(UPPER), [25.0, 30.0, 0.0])
    assert LIMITS.speed_max == 1.0


def test_inside_checks_every_axis_with_tolerance_and_rejects_non_finite() -> None:
    assert inside(np.zeros(3), LIMITS)
    assert inside(UPPER, LIMITS) and inside(LOWER, LIMITS)
    assert not inside(np.array([UPPER[0] + 1e-6, 0.0, 0.0]), LIMITS)
    assert inside(np.array([UPPER[0] + 1e-6, 0.0, 0.0]), LIMITS, tol=1e-5)
    assert not inside(np.array([0.0, 0.0, 1e-3]), LIMITS)  # roll is held at 0
    assert inside(np.array([0.0, 0.0, 1e-3]), LIMITS, tol=2e-3)
    assert not inside(np.array([NAN, 0.0, 0.0]), LIMITS, tol=INF)


@pytest.mark.parametrize(
    "kwargs", [{"flexion_max": -0.1}, {"rotation_max": NAN}, {"speed_max": 0.0}, {"extension_max": INF}]
)
def test_limits_that_exclude_the_neutral_pose_or_are_not_finite_are_refused(kwargs) -> None:
    with pytest.raises(ValueError):
        Limits(**kwargs)


def test_envelope_refuses_bad_lookahead_and_shapes() -> None:
    for bad in (0.0, -0.1, NAN, INF):
        with pytest.raises(ValueError):
            SafetyEnvelope(LIMITS, bad)
    with pytest.raises(ValueError):
        SafetyEnvelope().limit(0.0, np.zeros(2), np.zeros(3), DT)
    with pytest.raises(ValueError):
        SafetyEnvelope().limit(0.0, np.zeros(3), np.zeros((1, 3)), DT)


# ------------------------------------------------------------------------------------ angular speed


def test_angular_speed_is_the_true_speed_of_the_orientation_matrix() -> None:
    """|w| from a central difference of R(angles) (|R'|_F / sqrt 2 = |w|), at random poses and rates."""
    rng = np.random.default_rng(42)
    h = 1e-6
    for _ in range(200):
        pose = rng.uniform(-1.2, 1.2, 3)
        rates = rng.normal(size=3)
        r_dot = (head_matrix(pose + h * rates) - head_matrix(pose - h * rates)) / (2 * h)
        assert angular_speed(pose, rates) == pytest.approx(np.linalg.norm(r_dot) / math.sqrt(2), rel=1e-7)


def test_rotation_and_roll_axes_are_not_orthogonal_once_the_head_is_flexed() -> None:
    """The axes meet at 90° - flexion: rotating and rolling together is faster flexed down (same
    signs) than the rates' Euclidean norm; at flexion 0 (any roll) the norm is exact."""
    rates = np.array([0.0, 0.6, 0.6])
    norm = float(np.linalg.norm(rates))
    assert angular_speed(np.array([0.0, 0.3, 0.4]), rates) == pytest.approx(norm)
    flexed = math.radians(25.0)
    assert angular_speed(np.array([flexed, 0.0, 0.0]), rates) == pytest.approx(
        math.sqrt(0.72 + 0.72 * math.sin(flexed))
    )
    assert angular_speed(np.array([flexed, 0.0, 0.0]), rates) > 1.1 * norm


# ------------------------------------------------------------------------------------ limits


@pytest.mark.parametrize(("axis", "side", "out"), FACES)
def test_at_a_limit_the_outward_component_goes_and_the_tangential_one_stays(axis, side, out) -> None:
    env = SafetyEnvelope()
    rates = np.array([0.2, -0.3, 0.0])
    rates[axis] = 0.5 * out
    safe = env.limit(0.0, at_face(axis, side), rates, DT)
    assert safe[axis] == 0.0
    other = 1 - axis
    assert safe[other] == rates[other] and safe[2] == 0.0
    (event,) = env.drain_events()
    assert event.kind == "limit_slide" and "°" in event.detail
    assert f"rate {math.degrees(rates[axis]):.1f}°/s reduced to 0.0°/s" in event.detail


@pytest.mark.parametrize(("axis", "side", "out"), FACES)
def test_a_command_inward_from_a_limit_passes_unchanged(axis, side, out) -> None:
    env = SafetyEnvelope()
    rates = np.array([0.2, -0.3, 0.0])
    rates[axis] = -0.5 * out
    np.testing.assert_array_equal(env.limit(0.0, at_face(axis, side), rates, DT), rates)
    assert env.drain_events() == []


def test_in_a_corner_both_outward_components_go() -> None:
    env = SafetyEnvelope()
    safe = env.limit(0.0, np.array([UPPER[0], LOWER[1], 0.0]), np.array([0.4, -0.4, 0.0]), DT)
    np.testing.assert_array_equal(safe, np.zeros(3))
    safe = env.limit(DT, np.array([UPPER[0], LOWER[1], 0.0]), np.array([0.4, 0.4, 0.0]), DT)
    np.testing.assert_array_equal(safe, [0.0, 0.4, 0.0])


def test_outputs_obey_the_lookahead_contract() -> None:
    """pose + rates * max(dt, lookahead_s) stays inside, for random inside poses, commands and dt."""
    rng = np.random.default_rng(7)
    for _ in range(500):
        env = SafetyEnvelope(LIMITS, lookahead_s=float(rng.uniform(0.02, 0.3)))
        pose = np.append(rng.uniform(LOWER[:2], UPPER[:2]), 0.0)
        dt = float(rng.choice([0.0, DT, 0.5, 3.0]))
        safe = env.limit(0.0, pose, rng.normal(size=3) * 3.0, dt)
        assert inside(pose + safe * max(dt, env.lookahead_s), LIMITS, tol=1e-12)


def test_from_outside_only_inward_motion_passes_and_is_logged() -> None:
    env = SafetyEnvelope()
    pose = np.array([UPPER[0] + math.radians(2.0), 0.0, 0.0])  # pushed 2° past the flexion limit
    np.testing.assert_array_equal(env.limit(0.0, pose, np.array([0.3, 0.2, 0.0]), DT), [0.0, 0.2, 0.0])
    np.testing.assert_array_equal(env.limit(DT, pose, np.array([-0.3, 0.2, 0.0]), DT), [-0.3, 0.2, 0.0])
    np.testing.assert_array_equal(env.limit(2 * DT, pose, np.zeros(3), DT), np.zeros(3))  # not pushed
    kinds = [e.kind for e in env.drain_events()]
    assert kinds == ["outside_limits", "limit_slide"]


def test_approach_slows_so_a_lagging_device_stops_at_the_limit() -> None:
    """A device lagging by tau = lookahead_s, pushed at 5 rad/s: it arrives at the limit, never past."""
    env = SafetyEnvelope(LIMITS, lookahead_s=0.1)
    x, v, highest = np.zeros(3), np.zeros(3), -INF
    for k in range(100):
        x, v = lag_step(x, v, env.limit(k * DT, x, np.array([5.0, 0.0, 0.0]), DT), DT, 0.1)
        highest = max(highest, x[0])
    assert highest <= UPPER[0] + 1e-12
    assert x[0] > UPPER[0] - math.radians(0.05)


@pytest.mark.parametrize("glitch", ["backward", "nan"])
def test_a_clock_glitch_while_decelerating_cannot_make_the_lagging_device_overshoot(glitch) -> None:
    """The envelope's record of its own past outputs must not decay over a time it cannot trust."""
    for glitch_tick in range(5, 60):
        env = SafetyEnvelope(LIMITS, lookahead_s=0.1)
        x, v = np.zeros(3), np.zeros(3)
        for k in range(100):
            t = k * DT
            if k == glitch_tick:
                t = t - 1.0 if glitch == "backward" else NAN
            x, v = lag_step(x, v, env.limit(t, x, np.array([1.0, 0.0, 0.0]), DT), DT, 0.1)
            assert x[0] <= UPPER[0] + 1e-12, (glitch_tick, k)


# ------------------------------------------------------------------------------------ speed


@pytest.mark.parametrize("pose", [np.zeros(3), np.array([0.3, -0.2, 0.0]), np.array([-0.05, 0.5, 0.0])])
def test_the_speed_clamp_keeps_the_direction(pose) -> None:
    env = SafetyEnvelope(LIMITS, lookahead_s=0.02)  # a short look-ahead: no limit is near at 1 rad/s
    direction = np.array([0.3, -0.8, 0.0])
    safe = env.limit(0.0, pose, direction * 10.0, DT)
    assert angular_speed(pose, safe) == pytest.approx(LIMITS.speed_max)
    np.testing.assert_allclose(safe / np.linalg.norm(safe), direction / np.linalg.norm(direction))
    (event,) = env.drain_events()
    assert event.kind == "speed_limited" and "57.3°/s" in event.detail


def test_a_command_within_the_speed_limit_is_not_scaled() -> None:
    env = SafetyEnvelope()
    rates = np.array([0.1, 0.5, 0.0])
    np.testing.assert_array_equal(env.limit(0.0, np.zeros(3), rates, DT), rates)
    assert env.drain_events() == []


def test_while_rolling_back_the_speed_limit_holds_at_every_flexion() -> None:
    """Rotation and roll rates together: the output is slow enough at whatever flexion the head has."""
    env = SafetyEnvelope()
    safe = env.limit(0.0, np.array([0.0, 0.0, math.radians(5.0)]), np.array([0.0, 5.0, 0.0]), DT)
    for flexion in np.linspace(-math.pi / 2, math.pi / 2, 41):
        assert angular_speed(np.array([flexion, 0.0, 0.0]), safe) <= LIMITS.speed_max * (1 + 1e-12)


# ------------------------------------------------------------------------------------ roll


@pytest.mark.parametrize("roll_deg", [5.0, -5.0, 0.1])
def test_roll_returns_to_zero_without_crossing_it(roll_deg) -> None:
    env = SafetyEnvelope()
    x = np.array([0.1, 0.0, math.radians(roll_deg)])
    rolls = []
    for k in range(100):  # 2 s at 50 Hz, exact integrator, no roll commanded
        x = x + env.limit(k * DT, x, np.zeros(3), DT) * DT
        rolls.append(x[2])
    assert np.all(np.sign(rolls) == np.sign(roll_deg))  # never past zero
    assert np.all(np.diff(np.abs(rolls)) < 0.0)
    assert abs(rolls[-1]) < 1e-3 * math.radians(abs(roll_deg))
    (event,) = env.drain_events()
    assert event.kind == "roll_hold" and f"{roll_deg:.1f}°" in event.detail


def test_a_commanded_roll_is_removed_at_zero_roll() -> None:
    env = SafetyEnvelope()
    np.testing.assert_array_equal(env.limit(0.0, np.zeros(3), np.array([0.1, 0.1, 0.5]), DT), [0.1, 0.1, 0.0])
    (event,) = env.drain_events()
    assert event.kind == "roll_hold" and "28.6°/s" in event.detail


# ------------------------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("t", "pose", "rates", "dt"),
    [
        (0.0, [0.0, 0.0, 0.0], [NAN, 0.0, 0.0], DT),
        (0.0, [0.0, 0.0, 0.0], [0.0, INF, 0.0], DT),
        (0.0, [0.0, 0.0, 0.0], [0.0, 0.0, -INF], DT),
        (0.0, [0.0, 0.0, 0.0], [1e300, 0.0, 0.0], DT),
        (0.0, [0.0, 0.0, 0.0], [0.0, -1.5e3, 0.0], DT),
        (0.0, [NAN, 0.0, 0.0], [0.1, 0.0, 0.0], DT),
        (0.0, [0.0, 1e300, 0.0], [0.1, 0.0, 0.0], DT),
        (0.0, [0.0, 0.0, 0.0], [0.1, 0.0, 0.0], NAN),
        (0.0, [0.0, 0.0, 0.0], [0.1, 0.0, 0.0], INF),
        (NAN, [0.0, 0.0, 0.0], [0.1, 0.0, 0.0], DT),
    ],
)
def test_non_finite_or_huge_input_gives_a_zero_command_and_an_event(t, pose, rates, dt) -> None:
    env = SafetyEnvelope()
    env.limit(0.0, np.zeros(3), np.array([0.1, 0.0, 0.0]), DT)
    safe = env.limit(t, np.array(pose), np.array(rates), dt)
    np.testing.assert_array_equal(safe, np.zeros(3))
    (event,) = env.drain_events()
    assert event.kind == "non_finite" and math.isfinite(event.t) and "zero command" in event.detail


def test_a_large_but_plausible_burst_is_scaled_not_zeroed() -> None:
    env = SafetyEnvelope(LIMITS, lookahead_s=0.02)
    safe = env.limit(0.0, np.zeros(3), np.array([0.0, 500.0, 0.0]), DT)
    np.testing.assert_allclose(safe, [0.0, LIMITS.speed_max, 0.0])


# ------------------------------------------------------------------------------------ events


def test_events_are_logged_at_the_onset_of_an_episode_only() -> None:
    env = SafetyEnvelope()
    pose = at_face(0, "upper")
    t = 0.0
    for _ in range(100):  # 2 s hugging the flexion limit: one episode
        env.limit(t, pose, np.array([0.5, 0.1, 0.0]), DT)
        t += DT
    assert [e.kind for e in env.drain_events()] == ["limit_slide"]
    for k in range(100):  # into and away from the limit every other tick: the same kind of episode
        env.limit(t, pose, np.array([0.5 * (-1) ** k, 0.1, 0.0]), DT)
        t += DT
    assert env.drain_events() == []
    t += EPISODE_GAP_S  # quiet for the gap: the next push is a new episode
    env.limit(t, pose, np.array([0.5, 0.0, 0.0]), DT)
    (event,) = env.drain_events()
    assert event.kind == "limit_slide" and event.t == pytest.approx(t)


def test_each_limit_has_its_own_episodes() -> None:
    env = SafetyEnvelope()
    env.limit(0.0, at_face(0, "upper"), np.array([0.5, 0.0, 0.0]), DT)
    env.limit(DT, at_face(1, "lower"), np.array([0.0, -0.5, 0.0]), DT)
    details = [e.detail for e in env.drain_events()]
    assert len(details) == 2
    assert details[0].startswith("flexion limit 25.0°") and details[1].startswith("left rotation limit 30.0°")


def test_drain_events_empties_the_log() -> None:
    env = SafetyEnvelope()
    env.limit(0.0, np.zeros(3), np.array([NAN, 0.0, 0.0]), DT)
    assert len(env.drain_events()) == 1
    assert env.drain_events() == []


def test_a_roll_hold_within_the_estimates_noise_is_applied_but_not_logged() -> None:
    env = SafetyEnvelope()
    pose = np.array([0.1, 0.0, math.radians(0.01)])  # the FK network's roll wavers this much
    rates = env.limit(0.0, pose, np.zeros(3), DT)
    assert rates[2] < 0.0, "the hold still brings roll back"
    assert env.drain_events() == []
