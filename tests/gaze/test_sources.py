"""Live gaze sources over real LSL streams on loopback, the push source and the EMA filter."""

from __future__ import annotations

import time
import uuid

import numpy as np
import pylsl
import pytest

from app.gaze.filters import EmaFilter
from app.gaze.sources.base import GazeSample
from app.gaze.sources.lsl import LslGazeSource, LslSourceError
from app.gaze.sources.neon import CameraIntrinsics, NeonGazeSource
from app.gaze.sources.push import PushedGazeSource


def _outlet(name: str, channels: int, labels: list[str] | None = None) -> pylsl.StreamOutlet:
    info = pylsl.StreamInfo(name, "Gaze", channels, 200, pylsl.cf_float32, f"{name}-src")
    if labels:
        chans = info.desc().append_child("channels")
        for label in labels:
            chans.append_child("channel").append_child_value("label", label)
    return pylsl.StreamOutlet(info)


def _wait_for(source, predicate, timeout: float = 5.0):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        sample = source.latest()
        if sample is not None and predicate(sample):
            return sample
        time.sleep(0.01)
    raise AssertionError("no matching sample arrived")


def _unit(v: list[float]) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return a / np.linalg.norm(a)


def test_lsl_source_reads_nine_channels_with_corrected_timestamps() -> None:
    name = f"gaze-{uuid.uuid4().hex[:8]}"
    outlet = _outlet(name, 9)
    source = LslGazeSource(name=name, timeout=5.0)
    try:
        left, right, head = _unit([0.1, 0.0, 1.0]), _unit([0.12, 0.01, 1.0]), _unit([0.0, -0.2, 1.0])
        deadline = time.monotonic() + 5
        sample = None
        while time.monotonic() < deadline:
            stamp = pylsl.local_clock()
            outlet.push_sample([*left, *right, *head], stamp)
            time.sleep(0.005)
            sample = source.latest()
            if sample is not None:
                break
        assert sample is not None
        np.testing.assert_allclose(sample.eye_left, left, atol=1e-6)
        np.testing.assert_allclose(sample.eye_right, right, atol=1e-6)
        np.testing.assert_allclose(sample.head, head, atol=1e-6)
        # Same machine: the corrected sender time is within a few ms of now.
        assert abs(sample.t - pylsl.local_clock()) < 0.5
    finally:
        source.close()


def test_lsl_source_marks_closed_eyes_and_unmirrors_x() -> None:
    name = f"gaze-{uuid.uuid4().hex[:8]}"
    outlet = _outlet(name, 6)
    source = LslGazeSource(name=name, mirrored_x=True)
    try:

        def push_until(pred):  # type: ignore[no-untyped-def]
            for _ in range(500):
                outlet.push_sample([0.0, 0.0, 0.0, 0.3, 0.0, 0.95])
                time.sleep(0.005)
                s = source.latest()
                if s is not None and pred(s):
                    return s
            raise AssertionError("nothing arrived")

        sample = push_until(lambda s: True)
        assert not sample.valid_left and sample.valid_right
        assert sample.eye_right[0] < 0  # x was mirrored on the wire
        assert sample.head is None
    finally:
        source.close()


def test_lsl_source_rejects_wrong_layout_and_missing_stream() -> None:
    name = f"gaze-{uuid.uuid4().hex[:8]}"
    _keep = _outlet(name, 4)
    with pytest.raises(LslSourceError, match="4 channels"):
        LslGazeSource(name=name)
    with pytest.raises(LslSourceError, match="no LSL stream"):
        LslGazeSource(name=f"missing-{uuid.uuid4().hex}", timeout=0.5)
    del _keep


def test_neon_pixels_become_directions_through_the_intrinsics() -> None:
    name = f"dev_Neon Gaze {uuid.uuid4().hex[:6]}"
    outlet = _outlet(name, 2, ["x", "y"])
    intrinsics = CameraIntrinsics(fx=900, fy=900, cx=800, cy=600)
    source = NeonGazeSource(name=name, intrinsics=intrinsics)
    try:
        for _ in range(500):
            outlet.push_sample([800 + 900 * np.tan(np.radians(10)), 600.0])
            time.sleep(0.005)
            if source.latest() is not None:
                break
        sample = _wait_for(source, lambda s: True)
        yaw = np.degrees(np.arctan2(sample.eye_left[0], sample.eye_left[2]))
        pitch = np.degrees(np.arctan2(sample.eye_left[1], sample.eye_left[2]))
        assert yaw == pytest.approx(10.0, abs=0.01)
        assert pitch == pytest.approx(0.0, abs=0.01)
    finally:
        source.close()


def test_neon_eye_state_gives_each_eye_its_optical_axis() -> None:
    name = f"dev_Neon Gaze {uuid.uuid4().hex[:6]}"
    labels = ["x", "y"] + [f"optical_axis_{e}_{c}" for e in ("left", "right") for c in "xyz"]
    outlet = _outlet(name, len(labels), labels)
    source = NeonGazeSource(name=name)
    try:
        left, right = _unit([0.1, -0.2, 1.0]), _unit([-0.1, -0.2, 1.0])  # camera frame: y down
        for _ in range(500):
            outlet.push_sample([800.0, 600.0, *left, *right])
            time.sleep(0.005)
            if source.latest() is not None:
                break
        sample = _wait_for(source, lambda s: True)
        np.testing.assert_allclose(sample.eye_left, left * [1, -1, 1], atol=1e-6)
        np.testing.assert_allclose(sample.eye_right, right * [1, -1, 1], atol=1e-6)
    finally:
        source.close()


def test_pushed_source_validates_and_keeps_newest() -> None:
    source = PushedGazeSource()
    assert source.latest() is None
    source.push([0, 0, 1, 0, 0, 1], t=1.0)
    source.push([0.2, 0, 1, 0.2, 0, 1, 0, 0, 2], t=2.0)
    sample = source.latest()
    assert sample is not None and sample.t == 2.0
    np.testing.assert_allclose(np.linalg.norm(sample.eye_left), 1.0)
    np.testing.assert_allclose(sample.head, [0, 0, 1])
    for bad in ([1, 2, 3], [0, 0, 1, 0, 0, float("nan")]):
        with pytest.raises(ValueError):
            source.push(bad)
    assert source.received == 2


def test_ema_filter_weights_new_samples_and_holds_closed_eyes() -> None:
    f = EmaFilter(0.1)
    ahead, right = np.array([0.0, 0.0, 1.0]), _unit([1.0, 0.0, 1.0])
    first = f(GazeSample(0.0, ahead, ahead))
    np.testing.assert_allclose(first, [ahead, ahead])
    second = f(GazeSample(0.01, right, right))
    expected = 0.9 * ahead + 0.1 * right
    np.testing.assert_allclose(second[0], expected / np.linalg.norm(expected))
    held = f(GazeSample(0.02, np.zeros(3), right, valid_left=False))
    np.testing.assert_allclose(held[0], second[0])
    assert held[1][0] > second[1][0]
    with pytest.raises(ValueError):
        EmaFilter(0.0)
