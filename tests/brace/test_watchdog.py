"""The watchdog: each trigger, the latch, reset, and the ticks from a trigger to a zero command in a
50 Hz loop on a fake clock (with the simulated brace as the device)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest

from app.brace.envelope import SafetyEvent
from app.brace.simulated import SimulatedBrace
from app.brace.watchdog import Watchdog

HZ = 50
DT = 1.0 / HZ
GAZE_HZ = 120
NAN = math.nan
COMMAND = np.array([0.2, -0.1, 0.0])  # actuator velocities the loop sends while running


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@dataclass
class Run:
    commands: list[np.ndarray] = field(default_factory=list)
    events: list[tuple[int, SafetyEvent]] = field(default_factory=list)  # (tick, event)

    def first_zero_tick(self) -> int:
        return next(k for k, c in enumerate(self.commands) if not c.any())


def run_loop(
    watchdog: Watchdog,
    ticks: int,
    *,
    gaze_until: float = math.inf,
    controller_ok: Callable[[int], bool] = lambda k: True,
    estop_at: int | None = None,
    brace: SimulatedBrace | None = None,
    clock: FakeClock | None = None,
) -> Run:
    """A 50 Hz loop: gaze arrives at 120 Hz until `gaze_until`; each tick it checks the watchdog and
    commands zero whenever the watchdog has stopped the brace, else COMMAND."""
    clock = clock or FakeClock()
    run = Run()
    last_gaze: float | None = None
    for k in range(ticks):
        t = k * DT
        clock.now = t
        arrived = [i / GAZE_HZ for i in range(int(min(t, gaze_until) * GAZE_HZ) + 1)]
        last_gaze = arrived[-1] if arrived else last_gaze
        fault = brace.fault if brace is not None else None
        event = watchdog.check(t, last_gaze, controller_ok(k), fault)
        if event is not None:
            run.events.append((k, event))
        if estop_at == k:
            run.events.append((k, watchdog.estop(t, "dr. tester")))
        command = np.zeros(3) if watchdog.stopped else COMMAND
        if brace is not None:
            if watchdog.stopped:
                brace.stop()
            else:
                brace.command_velocities(command)
        run.commands.append(command)
    return run


# ------------------------------------------------------------------------------------ triggers


def test_no_trigger_no_stop() -> None:
    wd = Watchdog()
    run = run_loop(wd, 200)
    assert run.events == [] and not wd.stopped
    assert all(c.any() for c in run.commands)


def test_stale_gaze_stops_within_a_tick_of_100_ms() -> None:
    wd = Watchdog()
    run = run_loop(wd, 150, gaze_until=0.99)
    last_gaze = math.floor(0.99 * GAZE_HZ) / GAZE_HZ
    zero = run.first_zero_tick()
    stopped_after = zero * DT - last_gaze
    assert 0.1 < stopped_after <= 0.1 + DT + 1e-9  # the first tick past 100 ms stops the brace
    ((tick, event),) = run.events
    assert tick == zero and event.kind == "stale_gaze" and event.t == pytest.approx(zero * DT)
    assert "ms old (limit 100 ms)" in event.detail
    print(f"\nstale gaze: zero command {stopped_after * 1e3:.1f} ms after the last sample")


def test_gaze_exactly_100_ms_old_is_still_fresh() -> None:
    wd = Watchdog()
    assert wd.check(1.0, 0.9, True, None) is None  # 1.0 - 0.9 is just below 0.1 in floats
    assert wd.check(1.0 + 1e-9, 0.9, True, None) is not None


def test_no_gaze_yet_is_stale_after_100_ms_of_the_trial() -> None:
    wd = Watchdog()
    assert wd.check(0.0, None, True, None) is None
    assert wd.check(0.1, None, True, None) is None
    event = wd.check(0.12, None, True, None)
    assert event is not None and event.kind == "stale_gaze" and "no gaze for 120 ms" in event.detail


@pytest.mark.parametrize(("t", "gaze_t"), [(1.0, 1.5), (NAN, 0.9), (1.0, NAN), (math.inf, 0.9)])
def test_gaze_that_cannot_be_shown_fresh_is_stale(t, gaze_t) -> None:
    """A stamp 500 ms ahead of now, or a non-finite clock, cannot prove the gaze is current."""
    wd = Watchdog()
    event = wd.check(t, gaze_t, True, None)
    assert event is not None and event.kind == "stale_gaze" and math.isfinite(event.t)
    assert wd.stopped


def test_a_non_finite_controller_output_stops_on_the_same_tick() -> None:
    wd = Watchdog()
    run = run_loop(wd, 100, controller_ok=lambda k: k != 37)
    assert run.first_zero_tick() == 37
    ((tick, event),) = run.events
    assert tick == 37 and event.kind == "non_finite" and "non-finite" in event.detail


def test_a_device_fault_stops_on_the_first_tick_it_shows() -> None:
    clock = FakeClock()
    brace = SimulatedBrace(clock=clock)
    brace.connect()
    brace.inject_fault("motor 2 over current", at=1.234)
    wd = Watchdog()
    run = run_loop(wd, 100, brace=brace, clock=clock)
    zero = run.first_zero_tick()
    assert zero == math.ceil(1.234 / DT)  # the first tick at or after the fault
    assert zero * DT - 1.234 < DT
    ((tick, event),) = run.events
    assert tick == zero and event.kind == "device_fault" and "motor 2 over current" in event.detail
    assert all(not c.any() for c in run.commands[zero:])


def test_estop_stops_on_the_tick_it_is_pressed() -> None:
    wd = Watchdog()
    run = run_loop(wd, 100, estop_at=20)
    assert run.first_zero_tick() == 20
    ((tick, event),) = run.events
    assert tick == 20 and event.kind == "estop" and "dr. tester" in event.detail
    assert event.t == pytest.approx(20 * DT)


# ------------------------------------------------------------------------------------ latch


def test_a_trip_is_latched_after_the_trigger_clears() -> None:
    """Gaze lost for 0.3 s then back: the brace stays stopped, and the trip is reported once."""
    wd = Watchdog()
    run = run_loop(wd, 50, gaze_until=0.4)  # gaze gone from 0.4 s...
    zero = run.first_zero_tick()
    run_more = run_loop(wd, 100)  # ...and back (gaze every tick) on a new timeline
    assert all(not c.any() for c in run.commands[zero:] + run_more.commands)
    assert len(run.events) == 1 and run_more.events == []
    assert wd.stopped


def test_reset_releases_the_latch_and_a_present_trigger_trips_again() -> None:
    wd = Watchdog()
    assert wd.check(1.0, 1.0, False, None) is not None
    wd.reset()
    assert not wd.stopped
    assert wd.check(1.02, 1.02, True, None) is None and not wd.stopped  # all clear: runs again
    event = wd.check(1.04, 1.04, False, None)  # the controller fails again: a new trip
    assert event is not None and event.kind == "non_finite" and wd.stopped
    wd.reset()
    event = wd.check(1.06, 1.06, False, None)  # still failing right after a reset: trips at once
    assert event is not None and wd.stopped


def test_simultaneous_triggers_are_each_reported_on_consecutive_ticks() -> None:
    wd = Watchdog()
    first = wd.check(2.0, 1.0, False, "encoder lost")
    second = wd.check(2.02, 1.0, False, "encoder lost")
    third = wd.check(2.04, 1.0, False, "encoder lost")
    fourth = wd.check(2.06, 1.0, False, "encoder lost")
    assert [e.kind for e in (first, second, third) if e] == ["device_fault", "non_finite", "stale_gaze"]
    assert fourth is None and wd.stopped


def test_a_trigger_that_returns_while_stopped_is_reported_again() -> None:
    wd = Watchdog()
    assert wd.check(1.0, 1.0, False, None) is not None
    assert wd.check(1.02, 1.02, True, None) is None  # cleared, still latched
    assert wd.stopped
    event = wd.check(1.04, 1.04, False, None)
    assert event is not None and event.kind == "non_finite"


def test_estop_while_stopped_is_still_an_event() -> None:
    wd = Watchdog()
    wd.check(1.0, None, True, None)
    event = wd.estop(1.5, "api")
    assert event.kind == "estop" and event.t == 1.5 and wd.stopped


@pytest.mark.parametrize("bad", [0.0, -0.1, NAN, math.inf])
def test_watchdog_refuses_a_bad_stale_window(bad) -> None:
    with pytest.raises(ValueError):
        Watchdog(stale_after_s=bad)
