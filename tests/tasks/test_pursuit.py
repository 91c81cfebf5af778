"""Linear and arc pursuit (spec A.3, A.4, A.7): draw order, paths, per-frame scoring, colours."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.tasks.base import BLUE, GREEN, PURE_BLUE
from app.tasks.pursuit import ArcPursuit, LinearPursuit, _range
from app.tasks.run import make_task
from app.tasks.unity_random import UnityRandom

DT = 1.0 / 90.0
EYE = np.array([0.0, 1.35, 0.0])


def look_at(task: LinearPursuit | ArcPursuit) -> np.ndarray:
    return task.positions[0] - EYE


def test_linear_starts_at_0_5_10_and_draws_waypoint_x_then_y_in_15(scripted) -> None:
    rng = scripted([3.0, -7.0])
    task = LinearPursuit(rng)
    np.testing.assert_array_equal(task.positions[0], [0.0, 5.0, 10.0])
    assert rng.calls == [(-15.0, 15.0), (-15.0, 15.0)]
    assert task.waypoint == (3.0, -7.0)  # first draw is x, second is y


def test_linear_moves_at_5_per_second_on_z_10_without_overshoot(scripted) -> None:
    task = LinearPursuit(scripted([0.0, -5.0, 9.0, 9.0]))  # 10 m straight down, then the next waypoint
    for _ in range(89):
        before = task.positions[0].copy()
        task.step(DT, EYE, None)
        assert np.linalg.norm(task.positions[0] - before) == pytest.approx(5.0 * DT)
        assert task.positions[0, 2] == 10.0
    task.step(2.0, EYE, None)  # a long frame stops on the waypoint, never past it
    np.testing.assert_allclose(task.positions[0], [0.0, -5.0, 10.0])


def test_linear_next_waypoint_is_drawn_on_the_frame_after_arrival(scripted) -> None:
    rng = scripted([0.0, 5.0 - 5.0 * DT, 4.0, 5.0])  # first waypoint one frame away
    task = LinearPursuit(rng)
    task.step(DT, EYE, None)
    np.testing.assert_allclose(task.positions[0, :2], [0.0, 5.0 - 5.0 * DT])
    assert len(rng.calls) == 2  # arrived: nothing drawn yet
    task.step(DT, EYE, None)
    assert len(rng.calls) == 4 and task.waypoint == (4.0, 5.0)
    assert task.positions[0, 0] == pytest.approx(5.0 * DT, rel=1e-3)  # already moving toward it


def test_linear_seeded_trajectory_is_reproducible_and_stays_in_range() -> None:
    a, b, c = make_task("linear_pursuit", 43), make_task("linear_pursuit", 43), make_task("linear_pursuit", 7)
    path_a, path_b, path_c = [], [], []
    for _ in range(90 * 60):
        for task, path in ((a, path_a), (b, path_b), (c, path_c)):
            task.step(DT, EYE, None)
            path.append(task.positions[0].copy())
    np.testing.assert_array_equal(path_a, path_b)
    assert not np.allclose(path_a, path_c)
    assert np.abs(np.array(path_a)[:, :2]).max() <= 15.0


def test_pursuit_scores_frames_whose_first_hit_is_the_cube_and_a_miss_clears_focus() -> None:
    task = make_task("linear_pursuit")
    for _ in range(10):
        task.step(DT, EYE, look_at(task))  # aimed before the step; the cube moves 5.6 cm: still on it
    assert (task.score, task.total) == (10, 10)
    assert task.focused[0]
    task.step(DT, EYE, np.array([0.0, -1.0, 0.1]))  # looking at the floor
    assert (task.score, task.total) == (10, 11) and not task.focused[0]
    task.step(DT, EYE, look_at(task))
    task.step(DT, EYE, None)  # eyes closed count as a miss
    assert (task.score, task.total) == (11, 13) and not task.focused[0]


@pytest.mark.parametrize(("name", "unfocused"), [("linear_pursuit", PURE_BLUE), ("arc_pursuit", BLUE)])
def test_pursuit_colour_switches_instantly(name: str, unfocused: np.ndarray) -> None:
    task = make_task(name)
    np.testing.assert_array_equal(task.state().colours[0], unfocused)
    task.step(DT, EYE, task.positions[0] - EYE)
    np.testing.assert_array_equal(task.state().colours[0], GREEN)
    task.step(DT, EYE, None)
    np.testing.assert_array_equal(task.state().colours[0], unfocused)


def test_arc_draw_order_and_ranges(scripted) -> None:
    # At (0, 5): centre x in [-7, 7], centre y in [-2, 12]; then next-point x in [cx - r, cx + r],
    # the side (u < 0.5: below the centre), the direction (u < 0.5: counter-clockwise).
    rng = scripted([3.0, 5.0, 3.0, 0.2, 0.7])
    task = ArcPursuit(rng)
    assert rng.calls == [(-7.0, 7.0), (-2.0, 12.0), (0.0, 6.0), (0.0, 1.0), (0.0, 1.0)]
    assert task.centre == (3.0, 5.0) and task.radius == pytest.approx(3.0)
    assert task.next_point == pytest.approx((3.0, 2.0))  # u = 0.2 < 0.5: the lower intersection
    assert task.direction == -1.0  # u = 0.7: clockwise
    assert task.theta == pytest.approx(math.pi)


def test_arc_ranges_clamp_at_10_sqrt3(scripted) -> None:
    lim = 10.0 * math.sqrt(3.0)
    rng = scripted([17.0, 16.0, 17.0, 0.9, 0.1])
    task = ArcPursuit(scripted([0.0, 5.0, 0.0, 0.9, 0.1]))
    task.positions[0, :2] = (16.0, 16.0)  # near the corner of the range
    task.rng = rng
    task._new_arc()
    # centre ranges [16 - 7, min(17.32, 16 + 7)]; r = |(16, 16) - (17, 16)| = 1, next x in [16, 17.32]
    assert rng.calls[:3] == [(9.0, lim), (9.0, lim), (16.0, lim)]


def test_arc_moves_at_1_rad_per_second_on_its_circle_and_redraws_within_0_1(scripted) -> None:
    # Centre (3, 5), r = 3, counter-clockwise from angle pi to the next point at angle pi + 1.
    nx = 3.0 + 3.0 * math.cos(math.pi + 1.0)
    rng = scripted([3.0, 5.0, nx, 0.2, 0.2], fill=0.5)
    task = ArcPursuit(rng)
    assert task.direction == 1.0
    steps = 0
    while len(rng.calls) == 5:
        theta = task.theta
        task.step(DT, EYE, None)
        steps += 1
        if len(rng.calls) == 5:
            assert task.theta - theta == pytest.approx(DT)
            x, y, z = task.positions[0]
            assert math.hypot(x - 3.0, y - 5.0) == pytest.approx(3.0) and z == 10.0
    x, y, _ = task.positions[0]
    ny = 5.0 - math.sqrt(9.0 - (nx - 3.0) ** 2)
    assert math.hypot(x - nx, y - ny) < 0.1  # redrawn on the first frame inside the window
    assert steps * DT == pytest.approx(1.0, abs=0.1 / 3.0 + DT)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_arc_radius_at_most_7_sqrt2_and_next_point_on_the_circle(seed: int) -> None:
    lim = 10.0 * math.sqrt(3.0)
    task = make_task("arc_pursuit", seed)
    assert isinstance(task, ArcPursuit)
    start_y, arcs = 5.0, 0
    for _ in range(90 * 30):
        centre = task.centre
        task.step(DT, EYE, None)
        if task.centre != centre or arcs == 0:
            start_y = start_y if arcs == 0 else float(task.positions[0, 1])  # a new arc starts here
            arcs += 1
            cx, cy = task.centre
            nx, ny = task.next_point
            # Within the range the centre is at most 7 off in x and y. An arc that ended beyond
            # y = +-(lim + 7) (y is never clamped) inverts the centre-y range: up to |y| - lim off.
            assert task.radius <= math.hypot(7.0, max(7.0, abs(start_y) - lim)) + 1e-9
            assert math.hypot(nx - cx, ny - cy) == pytest.approx(task.radius, abs=1e-9)
            assert abs(cx) <= lim and abs(nx) <= lim
            assert abs(cy) <= max(lim, abs(start_y) - 7.0)  # beyond, between the swapped bounds
    assert arcs > 3


def test_arc_beyond_the_y_range_draws_like_unity(scripted) -> None:
    # At y = 26 the centre-y range is [max(-lim, 19), min(lim, 33)] = [19, 17.32]: inverted.
    lim = 10.0 * math.sqrt(3.0)
    task = ArcPursuit(scripted([0.0, 5.0, 0.0, 0.9, 0.1]))
    task.positions[0, :2] = (0.0, 26.0)
    task.rng = scripted([0.0, 18.0, 0.0, 0.9, 0.1])
    task._new_arc()
    assert task.rng.calls[1] == (lim, 19.0)  # drawn between the swapped bounds ...
    assert task.centre[1] == pytest.approx(19.0 + lim - 18.0)  # ... and mirrored, as Unity's Range is
    unity = UnityRandom(3)
    t = UnityRandom(3).value()
    assert _range(unity, 19.0, lim) == pytest.approx(lim - (lim - 19.0) * t)
