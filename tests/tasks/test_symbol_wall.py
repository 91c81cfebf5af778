"""The symbol wall: its layout (pairs, 90° span, reach within the brace's limits), seeding, the gaze
hit test, dwell and button finds, and the request sequence."""

from __future__ import annotations

import math
import threading
from dataclasses import replace

import numpy as np
import pytest

from app.brace.kinematics import head_matrix
from app.brace.limits import Limits
from app.geometry import DEFAULT_HEAD_ORIGIN, angle_between, normalize, pitch_yaw
from app.tasks.symbol_wall import COLOURS, SHAPES, SymbolWall, wall_hit, wall_layout

DT = 1.0 / 50.0  # the exo loop's tick
ORIGIN = DEFAULT_HEAD_ORIGIN
EYE_RANGE = math.radians(30.0)  # comfortable eye-in-head eccentricity


def _towards(point: np.ndarray, origin: np.ndarray = ORIGIN) -> np.ndarray:
    return normalize(np.asarray(point, dtype=np.float64) - origin)


def _look(wall: SymbolWall, index: int, ticks: int) -> None:
    for _ in range(ticks):
        wall.step(DT, ORIGIN, _towards(wall.layout.positions[index]))


def test_layout_holds_every_shape_colour_pair_once_on_a_grid() -> None:
    layout = wall_layout(5)
    pairs = set(zip(layout.shapes, layout.colours, strict=True))
    assert pairs == {(s, c) for s in SHAPES for c in COLOURS} and len(layout.shapes) == 48
    assert layout.positions.shape == (48, 3)
    assert np.allclose(layout.positions[:, 2], layout.distance)  # one wall plane
    xs, ys = np.unique(layout.positions[:, 0].round(9)), np.unique(layout.positions[:, 1].round(9))
    assert (len(xs), len(ys)) == (8, 6)
    assert len({tuple(p) for p in layout.positions.round(9)}) == 48  # one symbol per cell
    # Neighbours do not overlap: the squares' gaps are positive both ways.
    assert np.diff(xs).min() > layout.size and np.diff(ys).min() > layout.size
    assert layout.text(0) == f"{layout.colours[0]} {layout.shapes[0]}"
    moved = layout.positions.copy()
    moved[0, 2] += 0.1
    with pytest.raises(ValueError, match="plane"):  # the hit test relies on one plane
        replace(layout, positions=moved)


def test_layout_spans_ninety_degrees_of_yaw_from_the_head() -> None:
    layout = wall_layout(0)
    half = 0.5 * layout.size
    left = pitch_yaw(layout.positions - [half, 0.0, 0.0] - ORIGIN)[:, 1]
    right = pitch_yaw(layout.positions + [half, 0.0, 0.0] - ORIGIN)[:, 1]
    assert math.degrees(left.min()) == pytest.approx(-45.0, abs=0.5)
    assert math.degrees(right.max()) == pytest.approx(45.0, abs=0.5)


def test_every_symbol_is_reachable_within_the_brace_limits_plus_the_eyes() -> None:
    layout = wall_layout(0)
    lower, upper = Limits().as_bounds()
    flexion, rotation = np.meshgrid(
        np.linspace(lower[0], upper[0], 29), np.linspace(lower[1], upper[1], 61), indexing="ij"
    )
    poses = np.stack([flexion, rotation, np.zeros_like(flexion)], axis=-1).reshape(-1, 3)
    forwards = head_matrix(poses)[:, :, 2]  # (P, 3) head forward of every allowed pose
    towards = _towards(layout.positions)  # (48, 3)
    eccentricity = angle_between(forwards[:, None, :], towards[None, :, :])  # (P, 48)
    needed = eccentricity.min(axis=0)  # the eye's share at the best head pose, per symbol
    assert needed.max() < 0.6 * EYE_RANGE  # every symbol, comfortably
    # The head is needed: from straight ahead the outer columns are beyond the eye's range.
    ahead = angle_between(np.array([0.0, 0.0, 1.0]), towards)
    assert (ahead > EYE_RANGE + math.radians(5.0)).sum() >= 12


def test_layout_and_requests_follow_the_seed() -> None:
    a, b, c = wall_layout(7), wall_layout(7), wall_layout(8)
    assert a.shapes == b.shapes and a.colours == b.colours
    assert np.array_equal(a.positions, b.positions)
    assert (a.shapes, a.colours) != (c.shapes, c.colours)

    def requests(seed: int) -> list[int]:
        wall, out = SymbolWall(seed), []
        while wall.request >= 0:
            out.append(wall.request)
            wall.found()
        return out

    assert requests(7) == requests(7) != requests(8)


def test_hit_test_finds_the_square_the_ray_meets() -> None:
    layout = wall_layout(1)
    half = 0.5 * layout.size
    k = 19
    centre = layout.positions[k]
    assert wall_hit(layout, ORIGIN, _towards(centre)) == k
    # Edges count; a hair outside each edge does not (the gap between squares).
    for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1)):
        edge = centre.copy()
        edge[axis] += sign * (half - 1e-6)
        assert wall_hit(layout, ORIGIN, _towards(edge)) == k
        edge[axis] += sign * 2e-6
        assert wall_hit(layout, ORIGIN, _towards(edge)) == -1
    # From an eye beside the head origin the same point is hit.
    eye = ORIGIN + np.array([0.03, 0.0, -0.025])
    assert wall_hit(layout, eye, _towards(centre, eye)) == k
    # Away from the wall, along it, closed eyes, broken input: nothing.
    assert wall_hit(layout, ORIGIN, -_towards(centre)) == -1
    assert wall_hit(layout, ORIGIN, np.array([1.0, 0.0, 0.0])) == -1
    assert wall_hit(layout, ORIGIN, np.zeros(3)) == -1
    assert wall_hit(layout, ORIGIN, np.array([np.nan, 0.0, 1.0])) == -1
    assert wall_hit(layout, ORIGIN, np.array([0.0, np.inf, 1.0])) == -1
    beyond = centre + np.array([0.0, 0.0, 0.5])  # a ray starting past the wall never meets it
    assert wall_hit(layout, beyond, np.array([0.0, 0.0, 1.0])) == -1


def test_hit_test_agrees_with_a_direct_point_in_square_check() -> None:
    layout = wall_layout(2)
    half = 0.5 * layout.size
    rng = np.random.default_rng(0)
    lo, hi = layout.positions.min(axis=0) - layout.size, layout.positions.max(axis=0) + layout.size
    points = rng.uniform(lo, hi, size=(2000, 3))
    points[:, 2] = layout.distance
    hits = 0
    for p in points:
        inside = np.flatnonzero(np.all(np.abs(layout.positions[:, :2] - p[:2]) <= half, axis=1))
        expected = int(inside[0]) if inside.size else -1
        assert wall_hit(layout, ORIGIN, _towards(p)) == expected
        hits += expected >= 0
    assert 100 < hits < 1900  # both outcomes were exercised


def test_a_dwell_on_the_request_finds_it() -> None:
    wall = SymbolWall(3, dwell_s=0.5)
    first = wall.request
    _look(wall, first, 24)  # 0.48 s
    assert (wall.score, wall.request, wall.looked_at) == (0, first, first)
    _look(wall, first, 1)  # 0.5 s
    assert wall.score == 1 and wall.total == 2 and wall.request != first
    state = wall.state()
    assert (state.found, state.score, state.total) == (1, 1, 2)
    assert state.request_text == wall.layout.text(wall.request)
    assert state.time == pytest.approx(25 * DT)


def test_the_dwell_must_be_unbroken_and_on_the_request() -> None:
    wall = SymbolWall(3, dwell_s=0.5)
    target = wall.request
    other = (target + 1) % 48
    _look(wall, other, 100)  # a long look at the wrong symbol counts nothing
    assert wall.score == 0 and wall.looked_at == other
    _look(wall, target, 20)
    wall.step(DT, ORIGIN, None)  # a blink
    assert wall.looked_at == -1
    _look(wall, target, 20)
    wall.step(DT, ORIGIN, np.array([0.0, 1.0, 0.0]))  # a glance off the wall
    _look(wall, target, 20)
    assert wall.score == 0
    _look(wall, target, 5)
    assert wall.score == 1


def test_without_dwell_only_the_button_counts() -> None:
    wall = SymbolWall(4)
    first = wall.request
    _look(wall, first, 200)
    assert wall.score == 0 and wall.total == 1
    assert wall.found()
    assert (wall.score, wall.total) == (1, 2) and wall.request != first


def test_requests_never_repeat_and_run_out() -> None:
    wall = SymbolWall(9, dwell_s=0.2)
    seen = []
    while wall.request >= 0:
        seen.append(wall.request)
        if len(seen) % 2:
            _look(wall, wall.request, 10)  # every other one by dwell, the rest by the button
        else:
            assert wall.found()
        assert wall.score == len(seen) and wall.total == min(len(seen) + 1, 48)
    assert sorted(seen) == list(range(48))
    assert not wall.found()  # nothing left to count
    state = wall.state()
    assert (state.request, state.request_text, state.score, state.total) == (-1, "", 48, 48)


def test_button_presses_from_other_threads_count_once_each() -> None:
    wall = SymbolWall(6)
    counted: list[bool] = []
    lock = threading.Lock()

    def press() -> None:
        for _ in range(20):
            ok = wall.found()
            with lock:
                counted.append(ok)

    threads = [threading.Thread(target=press) for _ in range(4)]
    for thread in threads:
        thread.start()
    while any(thread.is_alive() for thread in threads):  # the loop keeps stepping meanwhile
        _look(wall, max(wall.request, 0), 1)
    assert len(counted) == 80 and sum(counted) == 48  # 48 presses counted, the other 32 refused
    assert (wall.score, wall.total, wall.request) == (48, 48, -1)


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="dwell_s"):
        SymbolWall(0, dwell_s=0.0)
    wall = SymbolWall(0)
    with pytest.raises(ValueError, match="dt"):
        wall.step(-0.01, ORIGIN, np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="dt"):
        wall.step(float("nan"), ORIGIN, np.array([0.0, 0.0, 1.0]))
