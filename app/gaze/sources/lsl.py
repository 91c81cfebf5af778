"""Gaze from a Lab Streaming Layer stream of eye-in-head directions.

Channel layouts (float32 or float64, any nominal rate):
- 6 channels: left eye x, y, z, right eye x, y, z (eye-in-head unit vectors);
- 9 channels: the same, then the head forward x, y, z in world.
Vectors are in the internal frame (x right, y up, z forward) unless `mirrored_x` is set (SRanipal and
the Unity recordings mirror x). An all-zero eye is a closed eye. Timestamps are the sender's LSL
clock, mapped to ours with `time_correction()`.
"""

from __future__ import annotations

import threading

import numpy as np
import pylsl

from app.gaze.sources.base import GazeSample, sample_from_row


class LslSourceError(RuntimeError):
    """The stream could not be found or has an unusable layout."""


def resolve_inlet(*, name: str | None, stream_type: str | None, timeout: float) -> pylsl.StreamInlet:
    """Resolve one stream by name (preferred) or type and open an inlet on it."""
    if name:
        found = pylsl.resolve_byprop("name", name, minimum=1, timeout=timeout)
    elif stream_type:
        found = pylsl.resolve_byprop("type", stream_type, minimum=1, timeout=timeout)
    else:
        raise LslSourceError("give a stream name or type to resolve")
    if not found:
        wanted = f"name {name!r}" if name else f"type {stream_type!r}"
        raise LslSourceError(f"no LSL stream with {wanted} within {timeout} s")
    return pylsl.StreamInlet(found[0], max_buflen=2, recover=True)


class InletReader:
    """Pulls chunks from an inlet on its own thread and keeps the newest row and its corrected time."""

    def __init__(self, inlet: pylsl.StreamInlet, *, poll_s: float = 0.002) -> None:
        self.inlet = inlet
        self.channels = inlet.info().channel_count()
        self._poll_s = poll_s
        self._lock = threading.Lock()
        self._row: np.ndarray | None = None
        self._t = 0.0
        self.received = 0
        self._stop = threading.Event()
        self._offset = inlet.time_correction(timeout=2.0)
        self._thread = threading.Thread(target=self._run, name="lsl-inlet", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        last_correction = pylsl.local_clock()
        while not self._stop.is_set():
            try:
                chunk, stamps = self.inlet.pull_chunk(timeout=self._poll_s)
            except pylsl.LostError:
                return  # the outlet is gone: the sample goes stale and the runtime's watchdog acts
            if stamps:
                row = np.asarray(chunk[-1], dtype=np.float64)
                with self._lock:
                    self._row, self._t = row, float(stamps[-1]) + self._offset
                    self.received += len(stamps)
            now = pylsl.local_clock()
            if now - last_correction > 5.0:  # clocks drift slowly; re-estimate now and then
                try:
                    self._offset = self.inlet.time_correction(timeout=0.5)
                except pylsl.TimeoutError:
                    pass
                last_correction = now

    def newest(self) -> tuple[float, np.ndarray] | None:
        with self._lock:
            return None if self._row is None else (self._t, self._row)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.inlet.close_stream()


class LslGazeSource:
    """Eye-in-head directions from an LSL stream (6 or 9 channels; see the module docstring)."""

    def __init__(
        self,
        *,
        name: str | None = None,
        stream_type: str | None = "Gaze",
        mirrored_x: bool = False,
        timeout: float = 5.0,
    ) -> None:
        inlet = resolve_inlet(name=name, stream_type=stream_type, timeout=timeout)
        channels = inlet.info().channel_count()
        if channels not in (6, 9):
            inlet.close_stream()
            raise LslSourceError(f"stream has {channels} channels; expected 6 (eyes) or 9 (eyes + head)")
        self.mirrored_x = mirrored_x
        self.reader = InletReader(inlet)

    def latest(self) -> GazeSample | None:
        newest = self.reader.newest()
        if newest is None:
            return None
        t, row = newest
        return sample_from_row(t, row, mirrored_x=self.mirrored_x)

    def close(self) -> None:
        self.reader.close()
