"""DC file format details (written by hand), malformed files, and the writer's round trip."""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.gaze.raw import (
    USER_COLUMNS,
    RecordingError,
    datetime_to_ticks,
    load_raw_trial,
    load_targets,
    read_table,
    read_user_table,
    ticks_to_datetime,
    write_object_file,
    write_user_file,
)
from app.gaze.trial import Targets, Trial

HEADER = ",".join(USER_COLUMNS) + ","
ROWS = [
    "638549094533391711,346140,24871,0.205658,0.128952,0.9700775,0.23526,0.1625061,0.9582367,-0.2432616,0.1413224,0.9596102,",
    "638549094533466812,346148,24873,0,0,0,0.2338409,0.178894,0.955658,-0.2414442,0.1458849,0.9593864,",
    "638549094533546812,346156,24873,3.051758E-05,0.1281281,0.9682922,0.2328033,0.1801758,0.9556732,-0.2414442,0.1458849,0.9593864,",
    "638549094533626812,346164,24874,0.2,0.1,0.97,0.23,0.18,0.955,-0.25,0.14,0.96,",
]


def _write(tmp_path: Path, lines: list[str], name: str = "User7_SmoothLinear_0.txt", end: str = "\n") -> Path:
    users = tmp_path / "Users"
    users.mkdir(exist_ok=True)
    path = users / name
    path.write_bytes((end.join(lines) + end).encode())
    return path


def test_hand_written_file_parses_and_unmirrors(tmp_path: Path) -> None:
    trial = load_raw_trial(_write(tmp_path, [HEADER, *ROWS]))
    assert (trial.participant, trial.task, trial.index) == ("7", "linear_pursuit", 0)
    assert trial.t_ms.tolist() == [346140, 346148, 346156, 346164]
    assert trial.valid_left.tolist() == [True, False, True, True] and trial.valid_right.all()
    assert np.all(trial.eye_left[1] == 0)
    raw = np.array([0.205658, 0.128952, 0.9700775])
    assert_allclose(trial.eye_left[0], raw * [-1, 1, 1] / np.linalg.norm(raw))
    assert trial.eye_left[2, 0] == pytest.approx(
        -3.051758e-05 / np.linalg.norm([3.051758e-05, 0.1281281, 0.9682922])
    )
    assert trial.head[0, 0] > 0  # stored -0.243 (mirrored) -> +0.243 right
    assert_allclose(np.linalg.norm(trial.head, axis=1), 1.0)  # renormalized from 0.99..1.006 norms
    assert trial.targets is None  # no ../Objects folder


def test_head_rows_drop_row_zero_and_repeats(tmp_path: Path) -> None:
    trial = load_raw_trial(_write(tmp_path, [HEADER, *ROWS]), rows="head")
    assert trial.t_ms.tolist() == [346148, 346164]  # row 0 dropped; row 2 repeats row 1's head


@pytest.mark.parametrize("end", ["\n", "\r\n"])
def test_no_trailing_comma_crlf_and_headerless(tmp_path: Path, end: str) -> None:
    plain = [r.rstrip(",") for r in ROWS]
    a = load_raw_trial(_write(tmp_path, [HEADER.rstrip(","), *plain], end=end))
    b = load_raw_trial(_write(tmp_path, [HEADER, *ROWS], name="User8_SmoothLinear_0.txt"))
    assert_allclose(a.observations, b.observations)
    assert read_user_table(_write(tmp_path, ROWS[:2], name="User7_None_0.txt")).shape == (2, 12)


def test_repeated_header_keeps_the_last_recording(tmp_path: Path) -> None:
    path = _write(tmp_path, [HEADER, *ROWS[:3], HEADER, *ROWS[1:]])
    table = read_table(path)
    assert table.segments == 2 and table.data.shape == (3, 12)
    assert load_raw_trial(path).t_ms.tolist() == [346148, 346156, 346164]
    # A recording that stopped right after its header leaves the previous one in charge.
    path = _write(tmp_path, [HEADER, *ROWS[:2], HEADER])
    assert read_table(path).segments == 1 and load_raw_trial(path).t_ms.tolist() == [346140, 346148]


@pytest.mark.parametrize(
    ("bad", "line", "reason"),
    [
        (ROWS[2].replace("0.1281281,", ""), 4, "expected 12 columns, found 11"),
        (ROWS[2] + "0.5,", 4, "expected 12 columns, found 13"),
        (ROWS[2].replace("0.1281281", "0.12x81281"), 4, "column 5 is not a number: '0.12x81281'"),
        (ROWS[2].replace("0.1281281", "nan"), 4, "column 5 is not a number"),
        (ROWS[2].replace("0.1281281", ""), 4, "column 5 is not a number: ''"),
        ("gaze_direct_L.x,oops", 4, "expected 12 columns, found 2"),
        (HEADER.replace("frame", "frame2"), 4, "column 1 is not a number: 'time(100ns)'"),
    ],
)
def test_malformed_line_names_file_and_line(tmp_path: Path, bad: str, line: int, reason: str) -> None:
    path = _write(tmp_path, [HEADER, ROWS[0], ROWS[1], bad, ROWS[3]])
    with pytest.raises(RecordingError) as err:
        load_raw_trial(path)
    assert str(path) in str(err.value) and f"line {line}: " in str(err.value) and reason in str(err.value)
    assert isinstance(err.value, ValueError)


def test_other_bad_files(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match=r"line 1: header has 3 columns"):
        load_raw_trial(_write(tmp_path, ["a,b,c", *ROWS]))
    with pytest.raises(RecordingError, match=r"line 1: header .* is not time\(100ns\)"):
        load_raw_trial(_write(tmp_path, [HEADER.replace("frame", "frames"), *ROWS]))
    with pytest.raises(RecordingError, match="no data rows"):
        load_raw_trial(_write(tmp_path, [HEADER]))
    with pytest.raises(RecordingError, match="goes backwards"):
        load_raw_trial(_write(tmp_path, [HEADER, ROWS[1], ROWS[0]]))
    with pytest.raises(RecordingError, match="file name"):
        load_raw_trial(_write(tmp_path, [HEADER, *ROWS], name="gaze.txt"))
    with pytest.raises(RecordingError, match="unknown task"):
        load_raw_trial(_write(tmp_path, [HEADER, *ROWS], name="User1_Juggling_0.txt"))
    path = tmp_path / "Users" / "User9_SmoothArc_0.txt"
    path.write_bytes(HEADER.encode() + b"\n" + ROWS[0].encode() + b"\n\xff\xfe\n")
    with pytest.raises(RecordingError, match=r"line 3: not UTF-8"):
        load_raw_trial(path)


def test_object_file_checks(tmp_path: Path) -> None:
    objects = tmp_path / "Objects"
    objects.mkdir()
    path = objects / "Object7_RapidMovement_0.txt"
    path.write_text("time(100ns),time_stamp(ms),object1.x,object1.y,object1.z,\n1,2,3,4,5,\n")
    with pytest.raises(RecordingError, match=r"header has 5 columns, expected 11"):
        load_targets(path, "rapid_search")
    assert load_targets(path, "LinearPursuit").positions.tolist() == [[[3.0, 4.0, 5.0]]]
    path.write_text("time(100ns),time_stamp(ms),object1.x,object1.z,object1.y,\n1,2,3,4,5,\n")
    with pytest.raises(RecordingError, match="name.x,name.y,name.z"):
        load_targets(path, "linear_pursuit")


def _synthetic_trial(n: int = 500, seed: int = 0) -> Trial:
    rng = np.random.default_rng(seed)

    def dirs() -> np.ndarray:
        v = rng.normal(size=(n, 3)) * [0.3, 0.3, 0.05] + [0, 0, 1]
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    valid_l, valid_r = rng.random(n) > 0.1, rng.random(n) > 0.1
    eye_l = np.where(valid_l[:, None], dirs(), 0.0)
    eye_r = np.where(valid_r[:, None], dirs(), 0.0)
    t_ms = 1000.0 + np.arange(n) * 1000.0 / 120.0  # non-integer: written as whole ms
    return Trial("synthetic7", "rapid_search", 2, t_ms, eye_l, eye_r, dirs(), valid_l, valid_r)


def test_writer_round_trip_synthetic(tmp_path: Path) -> None:
    trial = _synthetic_trial()
    path = tmp_path / "Users" / "Usersynthetic7_RapidMovement_2.txt"
    path.parent.mkdir()
    write_user_file(path, trial, start_ticks=638549094533391711)
    back = load_raw_trial(path)
    assert (back.participant, back.task, back.index) == ("synthetic7", "rapid_search", 2)
    assert_allclose(back.t_ms, np.rint(trial.t_ms))
    for name in ("eye_left", "eye_right", "head"):
        assert_allclose(getattr(back, name), getattr(trial, name), atol=2e-7)
    assert np.array_equal(back.valid_left, trial.valid_left) and np.array_equal(
        back.valid_right, trial.valid_right
    )
    lines = path.read_text().splitlines()
    assert lines[0] == HEADER and all(line.endswith(",") for line in lines)
    first = lines[1].split(",")
    assert first[0] == "638549094533391711" and first[1] == "1000" and first[2] == str(int(1000 * 0.09))
    table = read_user_table(path)
    assert np.all(np.diff(table[:, 2]) >= 0)  # frames never decrease
    assert_allclose(np.diff(table[:, 0]), np.diff(table[:, 1]) * 10_000, atol=256)  # ticks follow ms
    text = path.read_text()
    assert ",-0," not in text and "e-" not in text and "e+" not in text  # C# spelling: 0 and E-05


def test_writer_formats_like_csharp(tmp_path: Path) -> None:
    n = 3
    eye = np.array([[3.051758e-05, 0.0, 1.0], [-0.0, 0.1234567891, 0.99], [0.5, 0.5, 0.70710678]])
    ok = np.ones(n, dtype=bool)
    trial = Trial("1", "linear_pursuit", 0, np.array([0.0, 8.0, 17.0]), eye, eye, eye, ok, ~ok)
    path = tmp_path / "User1_SmoothLinear_0.txt"
    write_user_file(path, trial, frames=np.array([10, 10, 11]), start_ticks=5)
    rows = path.read_text().splitlines()[1:]
    assert rows[0] == "5,0,10,-3.051758E-05,0,1,0,0,0,-3.051758E-05,0,1,"
    assert rows[1] == "80005,8,10,0,0.1234568,0.99,0,0,0,0,0.1234568,0.99,"
    assert rows[2].split(",")[2] == "11"
    with pytest.raises(ValueError, match="frames"):
        write_user_file(path, trial, frames=np.arange(2))


def test_writer_round_trip_real_trial_with_targets(recordings_dir: Path, tmp_path: Path) -> None:
    source = load_raw_trial(recordings_dir / "Users" / "UserNarayani_RapidAvoid_1.txt")
    assert source.targets is not None
    (tmp_path / "Users").mkdir()
    (tmp_path / "Objects").mkdir()
    frames = read_user_table(recordings_dir / "Users" / "UserNarayani_RapidAvoid_1.txt")[:, 2]
    write_user_file(tmp_path / "Users" / "UserNarayani_RapidAvoid_1.txt", source, frames=frames)
    write_object_file(
        tmp_path / "Objects" / "ObjectNarayani_AvoidMovement_1.txt", source.targets, "rapid_search_avoidance"
    )
    back = load_raw_trial(
        tmp_path / "Users" / "UserNarayani_RapidAvoid_1.txt"
    )  # "auto" finds the Object file
    assert_allclose(back.observations, source.observations, atol=2e-7)
    assert np.array_equal(back.t_ms, source.t_ms)
    assert np.array_equal(back.valid_left, source.valid_left)
    assert back.targets is not None and back.targets.names == source.targets.names
    assert_allclose(back.targets.positions, source.targets.positions, rtol=1e-6)
    assert np.array_equal(back.targets.t_ms, source.targets.t_ms)
    # Written bytes equal the original apart from the wall-clock column and float spelling.
    orig = read_user_table(recordings_dir / "Users" / "UserNarayani_RapidAvoid_1.txt")
    assert np.array_equal(
        read_user_table(tmp_path / "Users" / "UserNarayani_RapidAvoid_1.txt")[:, 1:3], orig[:, 1:3]
    )
    # Head-change rows survive the round trip (same values -> same repeats).
    assert len(load_raw_trial(tmp_path / "Users" / "UserNarayani_RapidAvoid_1.txt", rows="head")) == len(
        load_raw_trial(recordings_dir / "Users" / "UserNarayani_RapidAvoid_1.txt", rows="head")
    )


def test_object_writer_checks_group_count(tmp_path: Path) -> None:
    targets = Targets(t_ms=np.array([0.0, 11.0]), positions=np.zeros((2, 1, 3)), names=("object1",))
    with pytest.raises(ValueError, match="3 target groups"):
        write_object_file(tmp_path / "o.txt", targets, "rapid_search")
    write_object_file(tmp_path / "Object1_LinearPursuit_0.txt", targets, "LinearPursuit", start_ticks=0)
    assert (tmp_path / "Object1_LinearPursuit_0.txt").read_text() == (
        "time(100ns),time_stamp(ms),object1.x,object1.y,object1.z,\n0,0,0,0,0,\n110000,11,0,0,0,\n"
    )


def test_ticks_round_trip() -> None:
    moment = datetime(2024, 6, 25, 14, 30, 53, 339171)
    ticks = datetime_to_ticks(moment)
    assert ticks_to_datetime(ticks) == moment
    assert ticks_to_datetime(638549094533391711).date().isoformat() == "2024-06-25"  # Narayani's session
