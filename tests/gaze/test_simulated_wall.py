"""The simulated wall searcher: closed-loop trials at the exo loop's 50 Hz, with the loop's EMA and gaze
ray, a head turned by a simple proportional controller (or held still), and the wall's dwell finds."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from app.brace.kinematics import head_forward
from app.brace.limits import Limits
from app.gaze.filters import EmaFilter
from app.gaze.sources.simulated_wall import SimulatedWallSearcher
from app.geometry import DEFAULT_HEAD_ORIGIN, angle_between, pitch_yaw
from app.runtime.trial_loop import gaze_in_world
from app.tasks.symbol_wall import SymbolWall

HZ = 50.0
DT = 1.0 / HZ
DEAD_ZONE = math.radians(5.0)  # the test controller leaves eye offsets this small to the eye
GAIN = 3.0  # 1/s: head speed per radian of eye offset beyond the dead zone
LIMITS = Limits()


@dataclass
class Run:
    wall: SymbolWall
    searcher: SimulatedWallSearcher
    found: list[int] = field(default_factory=list)  # symbols in the order found by the gaze's dwell
    skipped: list[int] = field(default_factory=list)  # requests the experimenter moved on from
    aims: list[int] = field(default_factory=list)  # per tick
    requests: list[int] = field(default_factory=list)  # per tick
    eyes: list[np.ndarray] = field(default_factory=list)  # per tick, (2, 2) eye-in-head [pitch, yaw]
    gaze: list[np.ndarray | None] = field(default_factory=list)  # per tick, unfiltered world gaze
    poses: list[np.ndarray] = field(default_factory=list)  # per tick, head angles


def _trial(
    seed: int,
    seconds: float,
    *,
    turn_head: bool,
    wall: SymbolWall | None = None,
    skip_after_s: float | None = None,
) -> Run:
    """Run the searcher against the wall as the exo loop does; the controller is a proportional one.

    With `skip_after_s`, a request not found in that time is skipped (the found button, pressed
    for it), so that a trial with a still head does not stall on the first symbol out of reach.
    """
    wall = wall or SymbolWall(seed, dwell_s=0.5)
    clock = [0.0]
    searcher = SimulatedWallSearcher(seed, clock=lambda: clock[0])
    searcher.begin(seed)
    run = Run(wall, searcher)
    ema = EmaFilter(0.1)  # the paper's factor at the exo loop
    lower, upper = LIMITS.as_bounds()
    pose = np.zeros(3)
    asked = 0.0  # when the current request was made
    for tick in range(int(round(seconds * HZ))):
        t = clock[0] = tick * DT
        if skip_after_s is not None and t - asked > skip_after_s and wall.request >= 0:
            run.skipped.append(wall.request)
            wall.found()
            asked = t
        forward = head_forward(pose)
        searcher.observe_wall(t, wall.layout, wall.request, forward)
        sample = searcher.latest()
        assert sample is not None and sample.t == t
        valid = (sample.valid_left, sample.valid_right)
        filtered = ema(sample)
        *_, origin, direction = gaze_in_world(forward, filtered, valid)
        request = wall.request
        wall.step(DT, origin, direction)
        if wall.request != request:
            run.found.append(request)
            asked = t
        run.aims.append(searcher.aim)
        run.requests.append(request)
        run.eyes.append(pitch_yaw(np.stack([sample.eye_left, sample.eye_right])))
        raw = gaze_in_world(forward, np.stack([sample.eye_left, sample.eye_right]), valid)[3]
        run.gaze.append(raw if valid[0] and valid[1] else None)
        run.poses.append(pose.copy())
        if turn_head:
            offset = pitch_yaw(filtered.sum(axis=0))  # [pitch, yaw] of the filtered eyes in the head
            rate = np.where(np.abs(offset) > DEAD_ZONE, GAIN * (offset - np.sign(offset) * DEAD_ZONE), 0.0)
            rate /= max(1.0, float(np.hypot(*rate)) / LIMITS.speed_max)
            pose = np.clip(pose + np.array([-rate[0], rate[1], 0.0]) * DT, lower, upper)
    return run


@pytest.fixture(scope="module")
def turning() -> list[Run]:
    return [_trial(seed, 90.0, turn_head=True) for seed in (1, 2)]


def test_a_turning_head_lets_the_searcher_find_a_plausible_number(turning: list[Run]) -> None:
    for run in turning:
        assert 5 < run.wall.score < 48
        assert min(run.found) >= 0 and len(set(run.found)) == len(run.found)
    # Found symbols span the wall, the outer columns (beyond the eyes' reach from straight ahead) too.
    yaws = np.abs(pitch_yaw(np.concatenate([r.wall.layout.positions[r.found] for r in turning]))[:, 1])
    assert yaws.max() > math.radians(40.0)


def test_eyes_stay_within_their_range_and_the_head_does_the_rest(turning: list[Run]) -> None:
    for run in turning:
        eyes = np.concatenate(run.eyes)
        p = run.searcher.params
        open_eyes = np.any(eyes != 0.0, axis=1)
        assert np.abs(eyes[open_eyes, 1]).max() < p.eye_range_yaw + math.radians(2.0)  # noise and bias
        assert eyes[open_eyes, 1].max() < math.radians(36.0) + math.radians(2.0)
        rotation = np.abs(np.array(run.poses)[:, 1])
        assert rotation.max() > math.radians(25.0)  # the controller did turn the head


def test_fixations_last_a_quarter_of_a_second(turning: list[Run]) -> None:
    """Velocity-threshold fixations (I-VT, 40°/s) of the world gaze: ~200-300 ms, as in visual search."""
    durations = []
    for run in turning:
        run_length = 0
        for a, b in zip(run.gaze[:-1], run.gaze[1:], strict=True):
            slow = a is not None and b is not None and math.degrees(float(angle_between(a, b))) * HZ < 40.0
            if slow:
                run_length += 1
            elif run_length:
                durations.append(run_length * DT)
                run_length = 0
    assert len(durations) > 300
    assert 0.18 <= float(np.median(durations)) <= 0.35


def test_search_is_guided_by_the_requested_colour(turning: list[Run]) -> None:
    for run in turning:
        colours = run.wall.layout.colours
        aims = np.array(run.aims)
        new = np.flatnonzero(np.r_[True, aims[1:] != aims[:-1]])  # the ticks a next symbol was chosen
        same = np.mean([colours[run.aims[i]] == colours[run.requests[i]] for i in new])
        assert len(new) > 50 and same > 0.4  # chance is 1/6


def test_with_the_head_still_only_symbols_within_the_eyes_reach_are_found() -> None:
    found = 0
    for seed in (3, 5):
        run = _trial(seed, 90.0, turn_head=False, skip_after_s=10.0)
        p = run.searcher.params
        yaws = np.abs(pitch_yaw(run.wall.layout.positions - DEFAULT_HEAD_ORIGIN)[:, 1])
        half = math.atan2(0.5 * run.wall.layout.size, run.wall.layout.distance)
        assert np.all(yaws[run.found] < p.eye_range_yaw + half)  # the dwell can land on the near edge
        assert any(yaws[r] > p.eye_range_yaw + half for r in run.skipped)  # asked for, never found
        found += len(run.found)
    assert found >= 4


def test_with_the_head_still_the_eyes_look_towards_an_unreachable_target() -> None:
    wall = SymbolWall(11, dwell_s=0.5)
    directions = wall.layout.positions - DEFAULT_HEAD_ORIGIN
    while abs(pitch_yaw(directions[wall.request])[1]) < math.radians(43.0):  # an outer-column request
        wall.found()
    target = wall.request
    side = math.copysign(1.0, pitch_yaw(directions[target])[1])
    run = _trial(11, 30.0, turn_head=False, wall=wall)
    assert run.wall.request == target and run.found == []  # never found
    eyes = np.array(run.eyes)  # (n, 2, 2)
    aiming = np.array(run.aims) == target
    assert aiming.sum() > HZ  # it keeps coming back to the target (over a second in all)
    yaws = eyes[aiming][..., 1][np.any(eyes[aiming] != 0.0, axis=-1)]
    # Resting at the edge of the eyes' range, on the target's side.
    assert np.median(side * yaws) > 0.8 * run.searcher.params.eye_range_yaw


def test_seeded_and_stamped_on_the_given_clock() -> None:
    def samples(seed: int) -> np.ndarray:
        run = _trial(seed, 3.0, turn_head=True)
        return np.array(run.eyes)

    assert np.array_equal(samples(5), samples(5))
    assert not np.array_equal(samples(5), samples(6))
    searcher = SimulatedWallSearcher(0)
    assert searcher.latest() is None and searcher.aim == -1
    with pytest.raises(ValueError, match="miss_probability"):
        SimulatedWallSearcher(0, miss_probability=1.0)
