"""The live trial loop with real recordings replayed as the gaze source."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from app.controllers.quadrant import QuadrantConfig, QuadrantController
from app.gaze.raw import load_raw_trial
from app.gaze.sources.replay import ReplaySource
from app.gaze.trial import Trial
from app.runtime.trial_loop import TrialSpec, run_trial


@pytest.fixture
def narayani_linear(recordings_dir) -> Trial:  # type: ignore[no-untyped-def]
    return load_raw_trial(recordings_dir / "Users" / "UserNarayani_SmoothLinear_0.txt", objects_path=None)


def _cut(trial: Trial, seconds: float) -> Trial:
    keep = trial.t_ms - trial.t_ms[0] <= seconds * 1000
    return Trial(
        participant=trial.participant,
        task=trial.task,
        index=trial.index,
        t_ms=trial.t_ms[keep],
        eye_left=trial.eye_left[keep],
        eye_right=trial.eye_right[keep],
        head=trial.head[keep],
        valid_left=trial.valid_left[keep],
        valid_right=trial.valid_right[keep],
    )


def test_controlled_trial_moves_the_head_scores_and_records(tmp_path, narayani_linear) -> None:  # type: ignore[no-untyped-def]
    frames, predictions = [], []
    spec = TrialSpec(
        task="linear_pursuit",
        seed=43,
        duration_s=2.0,
        kind="comparison",
        participant="T1",
        index=0,
        label="A",
    )
    outcome = run_trial(
        spec,
        source=ReplaySource(narayani_linear),
        controller=QuadrantController(QuadrantConfig()),
        stop=threading.Event(),
        recording_root=tmp_path,
        on_frame=frames.append,
        on_prediction=predictions.append,
    )
    assert outcome.status == "finished", outcome.reason
    # Real time: a late tick is skipped (counted as missed), never bunched up.
    assert outcome.ticks + outcome.missed == 180 and len(frames) == outcome.ticks
    assert outcome.total == outcome.ticks  # pursuit: every frame counts toward the total
    assert 0 <= outcome.score <= outcome.total
    assert len(predictions) > 0
    heads = np.array([p.head for p in predictions])
    assert np.ptp(heads, axis=0).max() > 1e-3  # the controller moved the view
    user, objects = outcome.recording
    back = load_raw_trial(user, objects_path=objects)
    assert len(back) == outcome.ticks
    np.testing.assert_allclose(back.head[-1], frames[-1].head_forward, atol=1e-5)
    assert back.targets is not None and back.targets.positions.shape == (outcome.ticks, 1, 3)
    np.testing.assert_allclose(back.targets.positions[-1, 0], frames[-1].task.positions[0], atol=1e-4)


def test_lost_source_aborts_and_keeps_what_was_recorded(tmp_path, narayani_linear) -> None:  # type: ignore[no-untyped-def]
    spec = TrialSpec(
        task="rapid_search",
        seed=1,
        duration_s=5.0,
        kind="comparison",
        participant="T2",
        index=1,
        lost_after_s=0.3,
    )
    outcome = run_trial(
        spec,
        source=ReplaySource(_cut(narayani_linear, 1.0)),
        controller=QuadrantController(QuadrantConfig()),
        stop=threading.Event(),
        recording_root=tmp_path,
    )
    assert outcome.status == "aborted" and "gaze source lost" in (outcome.reason or "")
    assert 90 <= outcome.ticks < 5 * 90
    back = load_raw_trial(outcome.recording[0], objects_path=None)
    assert len(back) == outcome.ticks


def test_stop_request_aborts(tmp_path, narayani_linear) -> None:  # type: ignore[no-untyped-def]
    stop = threading.Event()
    threading.Timer(0.3, stop.set).start()
    spec = TrialSpec(
        task="arc_pursuit", seed=2, duration_s=5.0, kind="familiarization", participant="T3", index=0
    )
    outcome = run_trial(
        spec, source=ReplaySource(narayani_linear), controller=None, stop=stop, recording_root=tmp_path
    )
    assert outcome.status == "aborted" and outcome.reason == "stopped by the experimenter"
    assert 0 < outcome.ticks < 90


def test_non_finite_controller_output_never_moves_the_view(tmp_path, narayani_linear) -> None:  # type: ignore[no-untyped-def]
    class Broken:
        name, hz, stateful = "broken", 90.0, False

        def reset(self, batch: int) -> None:
            pass

        def step(self, obs):  # type: ignore[no-untyped-def]
            return np.array([[np.nan, np.inf]])

    predictions = []
    spec = TrialSpec(
        task="linear_pursuit", seed=3, duration_s=0.5, kind="comparison", participant="T4", index=0
    )
    run_trial(
        spec,
        source=ReplaySource(narayani_linear),
        controller=Broken(),
        stop=threading.Event(),  # type: ignore[arg-type]
        recording_root=tmp_path,
        on_prediction=predictions.append,
    )
    assert predictions and all(np.allclose(p.head, [0, 0, 1]) for p in predictions)
