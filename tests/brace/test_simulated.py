"""The simulated brace: lag, damping, saturation, stopping (time to rest), faults, and its clock."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.brace.device import BraceDevice
from app.brace.kinematics import inverse, load_geometry
from app.brace.simulated import MAX_ACTUATOR_SPEED, REST_SPEED, SimulatedBrace

LAG = 0.03


class FakeClock:
    """Seconds that move only when a test says so."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


def _brace(**kwargs: object) -> tuple[SimulatedBrace, FakeClock]:
    clock = FakeClock()
    brace = SimulatedBrace(clock=clock, lag_s=LAG, **kwargs)  # type: ignore[arg-type]
    brace.connect()
    return brace, clock


def _euler(
    cmd: np.ndarray, seconds: float, dt: float = 1e-6, gain: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Independent reference: forward-Euler of lag dv/dt = gain * cmd - v from rest at 0."""
    q, v = np.zeros(3), np.zeros(3)
    for _ in range(round(seconds / dt)):
        q += v * dt
        v += (gain * cmd - v) * dt / LAG
    return q, v


def test_it_is_a_brace_device_starting_at_the_zero_pose() -> None:
    brace, _ = _brace()
    assert isinstance(brace, BraceDevice)
    assert_allclose(brace.read_actuators(), inverse(load_geometry(), np.zeros(3)))
    start = np.array([0.1, -0.2, 0.05])
    clock = FakeClock()
    other = SimulatedBrace(start=start, clock=clock)
    other.connect()
    assert_allclose(other.read_actuators(), start)
    assert brace.fault is None


def test_it_must_be_connected_and_takes_three_velocities() -> None:
    brace = SimulatedBrace(clock=FakeClock())
    with pytest.raises(RuntimeError, match="connect"):
        brace.read_actuators()
    with pytest.raises(RuntimeError, match="connect"):
        brace.command_velocities(np.zeros(3))
    brace.connect()
    with pytest.raises(ValueError, match="3 actuator velocities"):
        brace.command_velocities(np.zeros(2))
    brace.close()
    with pytest.raises(RuntimeError, match="connect"):
        brace.read_actuators()


def test_it_tracks_commanded_velocities_with_its_first_order_lag() -> None:
    brace, clock = _brace()
    cmd = np.array([1.0, -0.5, 0.25])
    brace.command_velocities(cmd)
    clock.advance(LAG)
    assert_allclose(brace.read_velocities(), cmd * (1 - math.exp(-1)), rtol=1e-9)  # 63% after one lag
    clock.advance(0.12 - LAG)
    q_ref, v_ref = _euler(cmd, 0.12)
    assert_allclose(brace.read_velocities(), v_ref, rtol=1e-4)
    assert_allclose(brace.read_actuators(), q_ref, rtol=1e-4)
    clock.advance(1.0)
    assert_allclose(brace.read_velocities(), cmd, rtol=1e-9)  # the command, once settled


def test_the_state_does_not_depend_on_how_often_it_is_read() -> None:
    often, c1 = _brace()
    once, c2 = _brace()
    for brace in (often, once):
        brace.command_velocities(np.array([2.0, 1.0, -1.0]))
    for _ in range(200):
        c1.advance(0.001)
        often.read_actuators()
    c2.advance(0.2)
    assert_allclose(often.read_actuators(), once.read_actuators(), rtol=1e-9)  # to clock rounding


def test_commands_saturate_at_the_actuator_speed_limit() -> None:
    brace, clock = _brace()
    brace.command_velocities(np.array([50.0, -50.0, 1.0]))
    peak = np.zeros(3)
    for _ in range(100):
        clock.advance(0.005)
        peak = np.maximum(peak, np.abs(brace.read_velocities()))
    assert np.all(peak <= MAX_ACTUATOR_SPEED + 1e-12)
    assert_allclose(brace.read_velocities(), [MAX_ACTUATOR_SPEED, -MAX_ACTUATOR_SPEED, 1.0], rtol=1e-6)


def test_damping_lowers_the_steady_speed() -> None:
    brace, clock = _brace(damping=0.5)
    cmd = np.array([0.6, -0.3, 0.9])
    brace.command_velocities(cmd)
    clock.advance(0.07)
    _, v_ref = _euler(cmd, 0.07, gain=1 / 1.5)
    assert_allclose(brace.read_velocities(), v_ref, rtol=1e-4)
    clock.advance(1.0)
    assert_allclose(brace.read_velocities(), cmd / 1.5, rtol=1e-9)


@pytest.mark.parametrize("speed", [0.3, 1.0, MAX_ACTUATOR_SPEED])
def test_stop_brings_the_actuators_to_rest_in_the_documented_time(speed: float) -> None:
    brace, clock = _brace()
    brace.command_velocities(np.array([speed, -speed, speed / 2]))
    clock.advance(1.0)
    q0 = brace.read_actuators()
    brace.stop()
    t0, tick = clock.t, 1e-4
    rest = np.full(3, np.nan)  # seconds until each actuator's velocity is exactly zero
    while np.isnan(rest).any():
        clock.advance(tick)
        v = brace.read_velocities()
        rest = np.where(np.isnan(rest) & (v == 0), clock.t - t0, rest)
        assert clock.t - t0 < 1.0, "the actuators never came to rest"
    expected = [brace.time_to_rest(s) for s in (speed, speed, speed / 2)]
    assert_allclose(rest, expected, atol=tick)
    assert rest.max() <= LAG * math.log(MAX_ACTUATOR_SPEED / REST_SPEED) + tick  # 0.17 s at most
    coast = brace.read_actuators() - q0
    assert_allclose(np.abs(coast), LAG * (np.abs([speed, speed, speed / 2]) - REST_SPEED), rtol=1e-6)
    clock.advance(1.0)
    assert_allclose(brace.read_actuators(), q0 + coast)  # and it stays there


def test_an_injected_fault_is_reported_brakes_and_ignores_commands() -> None:
    brace, clock = _brace()
    brace.command_velocities(np.ones(3))
    clock.advance(0.5)
    brace.inject_fault("motor 2 overcurrent")
    assert brace.fault == "motor 2 overcurrent"
    brace.command_velocities(np.ones(3))  # ignored: the drives are braking
    clock.advance(brace.time_to_rest(1.0) + 1e-6)
    assert_allclose(brace.read_velocities(), 0.0)
    brace.inject_fault("a second fault")
    assert brace.fault == "motor 2 overcurrent"  # the first cause stays latched
    brace.connect()  # re-enabling the drives clears it
    assert brace.fault is None
    brace.command_velocities(np.ones(3))
    clock.advance(1.0)
    assert_allclose(brace.read_velocities(), 1.0)


def test_a_scheduled_fault_trips_at_its_time_even_between_reads() -> None:
    brace, clock = _brace()
    brace.command_velocities(np.full(3, 2.0))
    brace.inject_fault("encoder lost", at=clock.t + 0.5)
    clock.advance(0.4)
    assert brace.fault is None
    clock.advance(0.1 + LAG)  # one lag past the fault, read for the first time
    assert brace.fault == "encoder lost"
    assert_allclose(brace.read_velocities(), 2.0 * math.exp(-1), rtol=1e-6)  # braking since t = 0.5


def test_a_non_finite_command_is_a_fault_not_motion() -> None:
    brace, clock = _brace()
    brace.command_velocities(np.array([0.5, np.nan, 0.0]))
    assert brace.fault is not None and "non-finite" in brace.fault
    clock.advance(1.0)
    assert_allclose(brace.read_actuators(), 0.0, atol=1e-12)


def test_the_default_clock_is_real_time() -> None:
    brace = SimulatedBrace()
    brace.connect()
    brace.command_velocities(np.ones(3))
    t0 = time.monotonic()
    time.sleep(0.05)
    q = brace.read_actuators()
    elapsed = time.monotonic() - t0
    assert np.all(q > 0) and np.all(q <= elapsed + 1e-3)
