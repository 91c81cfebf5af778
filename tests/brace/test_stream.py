"""The brace LSL stream read by a real inlet on loopback: layout, channel metadata, values, timestamps."""

from __future__ import annotations

import time
import uuid

import numpy as np
import pylsl

from app.brace.stream import CHANNELS, STREAM_TYPE, BraceOutlet


def test_an_inlet_reads_every_tick_with_its_timestamp_and_channel_labels() -> None:
    name = f"neckstudy-brace-test-{uuid.uuid4().hex[:8]}"
    outlet = BraceOutlet(f"{name}-src", name=name)
    found = pylsl.resolve_byprop("name", name, minimum=1, timeout=5.0)
    assert found and found[0].type() == STREAM_TYPE and found[0].channel_count() == 13
    inlet = pylsl.StreamInlet(found[0])
    info = inlet.info(timeout=5.0)
    channel = info.desc().child("channels").child("channel")
    labels = []
    while not channel.empty():
        labels.append((channel.child_value("label"), channel.child_value("unit")))
        channel = channel.next_sibling()
    assert labels == [(label, unit) for label, unit, _ in CHANNELS]
    inlet.open_stream(timeout=5.0)
    time.sleep(0.3)  # the inlet's connection is up before the first push, so nothing is lost

    rng = np.random.default_rng(0)
    sent = []
    t0 = pylsl.local_clock()
    for i in range(100):
        pose, q, rates, qdot = (rng.normal(size=3) for _ in range(4))
        stamp = t0 + i * 0.02
        outlet.push(stamp, pose, q, rates, qdot, stopped=i >= 90)
        sent.append((stamp, np.concatenate([pose, q, rates, qdot, [1.0 if i >= 90 else 0.0]])))

    rows: list[list[float]] = []
    stamps: list[float] = []
    deadline = time.monotonic() + 5.0
    while len(rows) < 100 and time.monotonic() < deadline:
        chunk, ts = inlet.pull_chunk(timeout=0.2)
        rows += chunk
        stamps += ts
    assert len(rows) == 100
    np.testing.assert_allclose(np.array(rows), np.array([row for _, row in sent]), rtol=0, atol=1e-12)
    # Same machine: the clock correction is ~0, so the stamps arrive as the loop set them.
    offset = inlet.time_correction(timeout=5.0)
    np.testing.assert_allclose(np.array(stamps) + offset, [s for s, _ in sent], atol=1e-3)
    assert [r[12] for r in rows[88:92]] == [0.0, 0.0, 1.0, 1.0]

    outlet.close()
    outlet.push(t0, *(np.zeros(3),) * 4, stopped=True)  # a push after close is a no-op, not a crash
    inlet.close_stream()
