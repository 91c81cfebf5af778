"""The engine and the replay against participant Narayani's real session (spec A.8, E; docs/scoring.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.gaze.discover import find_score_files, find_trials, load_trial
from app.gaze.scores import ScoreBook, load_scores
from app.gaze.trial import Trial
from app.tasks.pursuit import LinearPursuit
from app.tasks.replay import ReplayScore, replay_session, respawns
from app.tasks.search import RapidSearch
from app.tasks.unity_random import UnityRandom

WHO = "Narayani"


@pytest.fixture(scope="module")
def session(recordings_dir: Path) -> list[Trial]:
    refs = [r for r in find_trials(recordings_dir) if r.participant == WHO and r.objects_path is not None]
    assert len(refs) == 12, "Narayani has user and object files for all 12 trials"
    return [load_trial(r) for r in refs]


@pytest.fixture(scope="module")
def book(recordings_dir: Path) -> ScoreBook:
    return load_scores(find_score_files(recordings_dir)[0])


@pytest.fixture(scope="module")
def replayed(session: list[Trial]) -> dict[tuple[str, int], ReplayScore]:
    return {(s.task, s.index): s for s in replay_session(session)}


def _trials(session: list[Trial], task: str) -> list[Trial]:
    return sorted((t for t in session if t.task == task), key=lambda t: t.index)


def test_linear_engine_on_the_unity_stream_retraces_the_recorded_cube(session: list[Trial]) -> None:
    """One seed-43 stream across the three linear trials: same waypoints, same draws per trial."""
    rng = UnityRandom(43)
    draws = []
    for trial in _trials(session, "linear_pursuit"):
        assert trial.targets is not None
        logged = trial.targets.positions[:, 0]
        t_ms = trial.targets.t_ms
        task = LinearPursuit(rng)
        path = [task.positions[0].copy()]
        for m in range(1, len(t_ms)):
            # Frame m moves by the previous stopwatch interval (the log lags Time.deltaTime by a frame).
            dt = (t_ms[m - 1] - t_ms[m - 2]) / 1000.0 if m >= 2 else 0.017
            task.step(dt, np.zeros(3), None)
            path.append(task.positions[0].copy())
        error = np.linalg.norm(np.array(path) - logged, axis=1)
        assert np.median(error) < 0.12 and error.max() < 0.25  # a frame or two of clock drift, no more
        draws.append(rng.draws)
    assert draws == [28, 64, 96]  # each trial re-draws its first waypoint on enable


def test_recorded_rapid_spawns_are_the_stream_draws_in_engine_order(session: list[Trial]) -> None:
    """x then y per spawn, the three initial spawns in cube order, respawns in frame order (spec A.5)."""
    rng = UnityRandom(43)
    rng.skip(258)  # 96 linear draws + the arc trials' 162 (arc paths are not logged)
    for trial in _trials(session, "rapid_search"):
        assert trial.targets is not None
        positions = trial.targets.positions
        spawned = respawns(positions)
        spawned[0] = True
        for i, k in zip(*np.nonzero(spawned), strict=True):
            x = rng.uniform(-RapidSearch.SPAWN_RANGE, RapidSearch.SPAWN_RANGE)
            y = rng.uniform(-RapidSearch.SPAWN_RANGE, RapidSearch.SPAWN_RANGE)
            np.testing.assert_allclose(positions[i, k, :2], (x, y), atol=1e-3)
    assert rng.draws == 486  # the avoid trials' blue targets spawn next


def test_rapid_scores_and_totals_within_10_percent(replayed, book: ScoreBook) -> None:
    for index in range(3):
        s = replayed[("rapid_search", index)]
        rec = book.get(WHO, "rapid_search", index)
        assert rec is not None and s.score is not None and s.total is not None
        assert abs(s.total - rec.total) <= 0.1 * rec.total
        assert abs(s.score - rec.score) <= 0.1 * rec.score
        assert s.gaze_score is not None and s.gaze_score <= s.score  # the gaze-only replay finds fewer


def test_avoid_totals_from_the_stream_and_why_scores_are_missing(replayed, book: ScoreBook) -> None:
    for index in range(3):
        s = replayed[("rapid_search_avoidance", index)]
        rec = book.get(WHO, "rapid_search_avoidance", index)
        assert rec is not None and s.total is not None
        assert s.score is None and "blue targets not logged" in s.note
        if index < 2:
            assert (s.total, s.total_at_least) == (rec.total, False)
        else:
            assert s.total_at_least and s.total <= rec.total and s.total >= 0.9 * rec.total


def test_pursuit_totals_match_and_arc_paths_are_reported_missing(replayed, book: ScoreBook) -> None:
    for task in ("linear_pursuit", "arc_pursuit"):
        for index in range(3):
            s = replayed[(task, index)]
            rec = book.get(WHO, task, index)
            assert rec is not None and s.total == rec.total == s.frames
    assert all(replayed[("arc_pursuit", i)].score is None for i in range(3))
    assert "not logged" in replayed[("arc_pursuit", 0)].note


def test_linear_replay_reproduces_the_documented_gap(replayed) -> None:
    """docs/scoring.md reports these hit fractions; the gap to ScoreRecord is explained there."""
    documented = (21.0, 27.8, 25.8)
    for index, pct in enumerate(documented):
        s = replayed[("linear_pursuit", index)]
        assert s.fraction is not None
        assert 100 * s.fraction == pytest.approx(pct, abs=0.1)


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="the files lack the head roll and position DC raycast from: see docs/scoring.md",
)
def test_linear_hit_fraction_within_5_points_of_score_record(replayed, book: ScoreBook) -> None:
    for index in range(3):
        s = replayed[("linear_pursuit", index)]
        rec = book.get(WHO, "linear_pursuit", index)
        assert rec is not None and s.fraction is not None
        assert abs(s.fraction - rec.fraction) <= 0.05
