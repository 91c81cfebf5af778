"""Synthetic participants: raw-format output, reproducibility, and the eye–head model's properties."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.gaze.discover import load_all
from app.gaze.raw import read_user_table
from app.gaze.synthetic.generate import (
    draw_participant,
    generate_session,
    generate_trial,
    participant_id,
    write_trial,
)
from app.gaze.synthetic.model import (
    PARAM_RANGES,
    ParticipantParams,
    draw_params,
    head_shift,
    saccade_duration,
    saccade_peak_velocity,
)
from app.gaze.synthetic.participant import Participant, Samples, perceive
from app.gaze.trial import TASKS
from app.geometry import angle_between, direction_from_pitch_yaw, focal_point, head_rotation, pitch_yaw
from app.tasks.run import run_task

DEG = np.pi / 180.0
HZ = 1000.0  # the model can be sampled at any rate; 1 kHz resolves saccade velocity profiles


def _quiet(**changes: float) -> ParticipantParams:
    """A noiseless participant with the eye at rest straight ahead (simple expected values)."""
    base = draw_participant(0, 0).noiseless()
    return replace(base, eye_rest_pitch=0.0, eye_rest_yaw=0.0, **changes)


def _point(params: ParticipantParams, pitch_deg: float, yaw_deg: float, distance: float = 10.0) -> np.ndarray:
    """A world point in direction (pitch, yaw) from the participant's head origin."""
    return params.head_origin + distance * direction_from_pitch_yaw(np.radians([pitch_deg, yaw_deg]))


def _frames(duration: float) -> np.ndarray:
    return np.arange(int(duration * 90) + 1) / 90.0


def _drive(
    params: ParticipantParams,
    path: np.ndarray,
    duration: float,
    *,
    seed: int = 0,
    start_on_target: bool = False,
) -> Samples:
    """Run a participant (own head) at HZ against target positions (F, K, 3) on 90 Hz frames."""
    t = np.arange(1, int(duration * HZ)) / HZ
    who = Participant(params, seed, start_on_target=start_on_target)
    return who.advance(t, perceive(t, _frames(duration), path, params.perception_delay), True)


def _static(params: ParticipantParams, point: np.ndarray, duration: float = 2.0) -> Samples:
    return _drive(params, np.broadcast_to(point, (len(_frames(duration)), 1, 3)), duration)


def _world_gaze_error(params: ParticipantParams, s: Samples, point: np.ndarray) -> np.ndarray:
    """Angle (deg) between each eye's world ray (head ∘ eye) and the direction from that eye to `point`."""
    eyes = params.head_origin + np.einsum("nij,ej->nei", head_rotation(s.head), params.eye_offsets)
    want = point - eyes  # (n, 2, 3)
    got = np.stack([s.world_left, s.world_right], axis=1)
    return np.degrees(angle_between(got, want))


# --- raw files ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list]:
    root = tmp_path_factory.mktemp("synth")
    trials = generate_session(root, 0, seed=5, tasks=TASKS, trials=1, duration=10.0)
    return root, trials


def test_generated_files_load_through_the_raw_loader(session: tuple[Path, list]) -> None:
    root, generated = session
    loaded = load_all(root)
    assert [(t.participant, t.task, t.index) for t in loaded] == [
        (participant_id(0), task, 0) for task in TASKS
    ]
    for trial, synthetic in zip(loaded, generated, strict=True):
        mine = synthetic.trial
        assert len(trial) == 1201  # 10 s at 120 Hz, plus the first row (DC: 10801 for 90 s)
        np.testing.assert_array_equal(trial.valid_left, mine.valid_left)
        np.testing.assert_array_equal(trial.valid_right, mine.valid_right)
        open_ = trial.valid_left
        np.testing.assert_allclose(trial.eye_left[open_], mine.eye_left[open_], atol=1e-6)
        np.testing.assert_allclose(trial.head, mine.head, atol=1e-6)
        np.testing.assert_allclose(np.diff(trial.t_ms).mean(), 1000 / 120, rtol=1e-3)
        # The head is a 90 Hz Unity value held across 120 Hz rows: it repeats on ~25% of rows.
        repeats = np.mean(np.all(trial.head[1:] == trial.head[:-1], axis=1))
        assert 0.2 < repeats < 0.3
        assert trial.targets is not None and mine.targets is not None
        assert trial.targets.names == mine.targets.names
        assert len(trial.targets.t_ms) == 901  # one Object row per 90 Hz frame
        np.testing.assert_allclose(trial.targets.positions, mine.targets.positions, rtol=1e-6, atol=1e-5)


def test_the_object_file_is_what_the_task_did_with_the_gaze(session: tuple[Path, list]) -> None:
    """Replaying every frame's gaze ray through a fresh engine reproduces targets and scores exactly
    (the closed loop's shortcuts change nothing)."""
    _, generated = session
    for synthetic in generated:
        run = run_task(
            synthetic.trial.task,
            draw_participant(5, 0).head_origin,
            synthetic.rays,
            seed=synthetic.engine_seed,
        )
        np.testing.assert_array_equal(run.positions, synthetic.trial.targets.positions[1:])
        assert (run.score, run.total) == (synthetic.score, synthetic.total)
    search = [s for s in generated if s.trial.task.startswith("rapid")]
    assert all(s.total > 0 and s.score > 0 for s in search)  # cubes were found, not just timed out


def test_same_seed_same_files_and_other_seeds_differ(tmp_path: Path) -> None:
    def files(seed: int, name: str) -> dict[str, bytes]:
        root = tmp_path / name
        generate_session(root, 1, seed=seed, tasks=("arc_pursuit", "rapid_search"), trials=1, duration=4.0)
        return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*.txt"))}

    first, again, other = files(3, "a"), files(3, "b"), files(4, "c")
    assert first == again and len(first) == 4
    assert first.keys() == other.keys()
    assert all(first[name] != other[name] for name in first)


def test_participants_differ_and_parameters_stay_in_their_ranges() -> None:
    a, b = draw_participant(0, 0), draw_participant(0, 1)
    assert a != b and draw_participant(0, 0) == a
    for seed in range(20):
        p = draw_params(np.random.default_rng(seed))
        assert 10 * DEG <= p.head_threshold <= 25 * DEG
        assert 0.15 <= p.latency_min <= p.latency_max <= 0.25
        assert PARAM_RANGES["pursuit_gain"][0] <= p.pursuit_gain <= PARAM_RANGES["pursuit_gain"][1] < 1
    with pytest.raises(ValueError, match="unknown parameter"):
        draw_params(np.random.default_rng(0), {"no_such": (0, 1)})


# --- blinks ---------------------------------------------------------------------------------------


def test_blinks_are_exact_zeros_and_independent_per_eye(tmp_path: Path) -> None:
    params = replace(draw_participant(2, 0), blink_rate=1.0, blink_both_probability=0.6, dropout_rate=0.5)
    synthetic = generate_trial(params, "rapid_search", seed=1, duration=30.0, participant="b")
    trial = synthetic.trial
    user, _ = write_trial(tmp_path, synthetic, start_ticks=0)
    table = read_user_table(user)
    for eye, valid in ((table[:, 3:6], trial.valid_left), (table[:, 6:9], trial.valid_right)):
        assert (~valid).sum() > 100
        assert np.all(eye[~valid] == 0.0)  # the tracker's closed eye: exactly (0, 0, 0)
        assert np.all(np.linalg.norm(eye[valid], axis=1) > 0.99)
    only_left = np.sum(~trial.valid_left & trial.valid_right)
    only_right = np.sum(trial.valid_left & ~trial.valid_right)
    both = np.sum(~trial.valid_left & ~trial.valid_right)
    assert only_left > 0 and only_right > 0 and both > max(only_left, only_right)
    # Blinks of both eyes last 8-22 rows give or take each eye's jitter (some are longer losses).
    closed = ~trial.valid_left & ~trial.valid_right
    edges = np.diff(np.concatenate([[0], closed.astype(int), [0]]))
    lengths = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    assert np.median(lengths) >= params.blink_rows_min - 2 * params.blink_eye_jitter
    assert np.percentile(lengths, 75) <= params.blink_rows_max + 2


# --- eye–head coordination ------------------------------------------------------------------------


def test_vor_keeps_gaze_on_target_while_the_head_turns() -> None:
    params = _quiet(eye_range_yaw=60 * DEG)
    point = _point(params, 0.0, 40.0)
    s = _static(params, point)
    head_yaw = np.degrees(pitch_yaw(s.head)[:, 1])
    speed = np.abs(np.gradient(head_yaw, s.t))
    err = _world_gaze_error(params, s, point)
    landed = np.argmax(err.max(axis=1) < 0.01)  # the saccade has ended
    moving = (speed > 20.0) & (np.arange(len(s.t)) > landed)
    assert moving.sum() > 100  # the head turned after the saccade landed
    assert head_yaw[moving][-1] - head_yaw[moving][0] > 10.0
    assert err[moving].max() < 0.1  # gaze (head ∘ eye) stays on target
    eye_yaw = np.degrees(pitch_yaw(s.eye_left)[:, 1])
    np.testing.assert_allclose(
        np.diff(eye_yaw[moving]), -np.diff(head_yaw[moving]), atol=0.05
    )  # counter-rotation


def test_vergence_both_eyes_meet_at_the_target() -> None:
    params = _quiet()
    point = params.head_origin + np.array([0.6, 0.3, 2.5])
    s = _static(params, point, duration=1.5)
    rot = head_rotation(s.head[-200:])
    eyes = params.head_origin + np.einsum("nij,ej->nei", rot, params.eye_offsets)
    fp, ok = focal_point(eyes[:, 0], s.world_left[-200:], eyes[:, 1], s.world_right[-200:])
    assert ok.all()
    assert np.linalg.norm(fp - point, axis=1).max() < 0.01
    assert np.degrees(angle_between(s.eye_left[-1], s.eye_right[-1])) > 1.0  # converged, not parallel


def _saccade_peaks(s: Samples) -> list[tuple[float, float]]:
    """(amplitude deg, peak velocity deg/s) of each gaze saccade (world gaze speed > 30 deg/s)."""
    g = np.degrees(pitch_yaw(s.world_left))
    speed = np.hypot(*np.gradient(g, s.t, axis=0).T)
    fast = np.concatenate([[0], (speed > 30.0).astype(int), [0]])
    starts, ends = np.flatnonzero(np.diff(fast) == 1), np.flatnonzero(np.diff(fast) == -1)
    return [
        (float(np.hypot(*(g[e - 1] - g[b]))), float(speed[b:e].max()))
        for b, e in zip(starts, ends, strict=True)
    ]


def test_saccades_follow_the_main_sequence() -> None:
    params = _quiet(eye_range_yaw=80 * DEG)
    yaws = np.array([0.0, 3.0, 9.0, 21.0, 45.0])  # the target steps by 3, 6, 12 and 24 deg every 1.5 s
    frames = _frames(7.0)
    path = np.stack([_point(params, 0.0, y) for y in yaws[np.minimum(frames // 1.5, 4).astype(int)]])
    peaks = _saccade_peaks(_drive(params, path[:, None, :], 7.0, start_on_target=True))
    assert len(peaks) == 4
    amp, vel = np.array(peaks).T
    np.testing.assert_allclose(amp, [3, 6, 12, 24], atol=0.3)
    assert np.all(np.diff(vel) > 0)  # peak velocity rises with amplitude ...
    assert np.all(np.diff(vel / amp) < 0)  # ... and saturates
    np.testing.assert_allclose(vel, np.degrees(saccade_peak_velocity(np.radians(amp), params)), rtol=0.05)
    # Duration law ~ 2.2 ms/deg + 21 ms.
    assert 0.04 < saccade_duration(10 * DEG, params) < 0.05


@pytest.mark.parametrize("yaw", [4.0, 8.0])
def test_head_stays_still_for_small_gaze_offsets(yaw: float) -> None:
    params = _quiet(head_threshold=10 * DEG)
    point = _point(params, 0.0, yaw)
    s = _static(params, point)
    assert np.all(s.head == s.head[0])  # not a hair of head motion
    assert _world_gaze_error(params, s, point)[-1].max() < 0.05  # the eye alone took the gaze there


def test_head_moves_for_large_offsets_with_a_share_rising_with_eccentricity() -> None:
    # Gain 0.8: the eye's offset left after one head movement, 0.2·|E| + 0.8·5 deg, stays below the
    # 15 deg dead zone, so one movement each.
    params = _quiet(head_threshold=15 * DEG, head_residual=5 * DEG, head_gain_yaw=0.8, eye_range_yaw=60 * DEG)
    shares = []
    for yaw in (20.0, 30.0, 45.0):
        s = _static(params, _point(params, 0.0, yaw), duration=2.5)
        head_yaw = np.degrees(pitch_yaw(s.head[-1])[1])
        np.testing.assert_allclose(head_yaw, params.head_gain_yaw * (yaw - 5.0), atol=0.2)
        shares.append(head_yaw / yaw)
    assert shares == sorted(shares)
    assert np.all(head_shift(np.radians([0.0, 14.9]), params) == 0)


def test_head_peak_velocity_grows_with_amplitude() -> None:
    params = _quiet(head_threshold=10 * DEG, eye_range_yaw=60 * DEG)
    peaks = []
    for yaw in (20.0, 35.0, 50.0):
        s = _static(params, _point(params, 0.0, yaw), duration=2.5)
        peaks.append(np.abs(np.gradient(np.degrees(pitch_yaw(s.head)[:, 1]), s.t)).max())
    assert peaks == sorted(peaks) and peaks[0] > 20.0


def test_pursuit_lags_with_gain_below_one_and_catches_up_with_saccades() -> None:
    params = _quiet(pursuit_gain=0.8, catch_up_threshold=2 * DEG, eye_range_yaw=60 * DEG)
    path_t = _frames(6.0)
    x = -12.0 + 5.0 * path_t  # the linear cube's 5 m/s across the z = 10 plane
    path = np.stack([x, np.full_like(x, 2.0), np.full_like(x, 10.0)], axis=1)[:, None, :]
    s = _drive(params, path, 6.0, start_on_target=True)
    target = np.degrees(pitch_yaw(perceive(s.t, path_t, path, 0.0)[:, 0] - params.head_origin))
    gaze = np.degrees(pitch_yaw(s.world_left))
    err = np.hypot(*(target - gaze).T)[s.t > 0.5]  # after the motion onset has been seen
    # Error grows at 0.2 x ~28 deg/s past the 2 deg threshold for one latency, then a catch-up.
    assert np.percentile(err, 90) < 3.0 and err.max() < 4.0
    catch_ups = [a for a, v in _saccade_peaks(s) if v > 80.0]
    assert len(catch_ups) >= 3  # error builds up at gain 0.8 and is corrected by saccades


def test_eye_in_head_stays_within_its_range() -> None:
    params = _quiet(eye_range_yaw=30 * DEG, head_threshold=25 * DEG, head_duration_base=0.6)
    s = _static(params, _point(params, 0.0, 50.0))
    yaw = np.degrees(pitch_yaw(s.eye_left)[:, 1])
    assert yaw.max() <= 30.0 + 1e-9
    assert yaw.max() > 29.0  # it went to the limit while the slow head caught up


def test_chunked_and_one_shot_runs_agree() -> None:
    """The online form advances the same model one sample at a time: chunking changes nothing."""
    params = draw_participant(1, 2)
    path_t = _frames(3.0)
    path = np.stack([_point(params, 10 * np.sin(a), 30 * np.sin(2 * a)) for a in path_t])[:, None, :]
    t = np.arange(1, 1080) / 360.0
    seen = perceive(t, path_t, path, params.perception_delay)
    whole = Participant(params, 9).advance(t, seen, True)
    parts = Participant(params, 9)
    cuts = np.unique(np.concatenate([[0, len(t)], np.random.default_rng(0).integers(1, len(t), 60)]))
    pieces = [parts.advance(t[a:b], seen[a:b], True) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    for name in ("eye_left", "eye_right", "head", "valid_left"):
        np.testing.assert_allclose(
            np.concatenate([getattr(p, name) for p in pieces]), getattr(whole, name), atol=1e-9
        )


def test_a_90_s_trial_is_generated_in_well_under_a_few_seconds() -> None:
    """CPU time, so that other load on the machine does not flake it (wall time is printed too)."""
    params = draw_participant(0, 4)
    cpu, wall = {}, {}
    for task in TASKS:
        start, start_wall = time.process_time(), time.perf_counter()
        synthetic = generate_trial(params, task, seed=2, duration=90.0)
        cpu[task], wall[task] = time.process_time() - start, time.perf_counter() - start_wall
        assert len(synthetic.trial) == 10801
    print("90 s trial generation, CPU s:", {k: round(v, 3) for k, v in cpu.items()})
    print("90 s trial generation, wall s:", {k: round(v, 3) for k, v in wall.items()})
    assert max(cpu.values()) < 3.0  # pursuit ~0.15 s, search ~0.8 s on a slow shared machine
