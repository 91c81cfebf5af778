"""Live VR loop: a simulated participant, a controller and both viewers with a connected client each.

Measures tick-period jitter, missed ticks, gaze-sample -> scene-update latency and CPU over one run
at 90 Hz, then how many such sessions at once still hold 90 Hz (missed ticks under 1% and p99
latency under 15 ms in every session).

The viewers' clients (raw websocket clients that take every message, as a browser would) run in a
child process, as browsers do: in this process their receiving threads would compete for the
interpreter lock the sessions share, and their CPU would be counted as the server's.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np

from app.api.live_state import attach_scenes
from app.bench.figures import Figure
from app.controllers.registry import load
from app.gaze.sources.simulated import SimulatedParticipantSource
from app.runtime.frames import LiveFrame
from app.runtime.manager import SessionRuntime
from app.runtime.trial_loop import TrialOutcome, TrialSpec

SECTION = "live"
TASK = "rapid_search_avoidance"  # the busiest scene: six cubes, distractors, hit tests
CONTROLLER = "lstm"
TICK_HZ = 90


@contextmanager
def _browsers(ports: list[int]) -> Iterator[None]:
    """One raw client per port, held by a child process until the block ends."""
    child = subprocess.Popen(
        [sys.executable, "-m", "app.viewer.wire_client", *map(str, ports)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout is not None
        if child.stdout.readline().strip() != "ready":
            raise RuntimeError("the client process did not connect")
        yield
    finally:
        assert child.stdin is not None
        child.stdin.close()
        child.wait(timeout=30)


def _run_sessions(n: int, duration_s: float, root: Path) -> tuple[list[TrialOutcome], np.ndarray, float]:
    """n live sessions at once, each with both viewers and one client per viewer.

    Returns the outcomes, the latencies (ms, every session's participant frames) and the process
    CPU as a fraction of one core over the trials.
    """
    latencies: list[float] = []
    lock = threading.Lock()

    def after_show(role: str, frame: LiveFrame) -> None:
        if role == "participant" and frame.sample_time is not None:
            with lock:
                latencies.append((time.monotonic() - frame.sample_time) * 1000.0)

    outcomes: list[TrialOutcome] = []
    with ExitStack() as stack:
        runtimes, ports = [], []
        for i in range(n):
            runtime = SessionRuntime(
                session_id=i, source=SimulatedParticipantSource(seed=i), recording_root=root
            )
            ports += attach_scenes(runtime, after_show=after_show).values()
            stack.callback(runtime.close)
            runtimes.append(runtime)
        stack.enter_context(_browsers(ports))
        time.sleep(0.5)  # let the clients finish their handshakes
        cpu0, wall0 = time.process_time(), time.perf_counter()
        for i, runtime in enumerate(runtimes):
            spec = TrialSpec(
                task=TASK,
                seed=i,
                duration_s=duration_s,
                kind="comparison",
                participant=f"B{i}",
                index=i,
                label="A",
                controller_name=CONTROLLER,
            )
            runtime.start(i, spec, load(CONTROLLER), lambda _id, o: outcomes.append(o))
        for runtime in runtimes:
            runtime.wait()
        cpu = (time.process_time() - cpu0) / (time.perf_counter() - wall0)
    return outcomes, np.asarray(latencies), cpu


def _missed_percent(outcome: TrialOutcome) -> float:
    return 100.0 * outcome.missed / max(outcome.ticks + outcome.missed, 1)


def run(quick: bool) -> list[Figure]:
    duration = 20.0 if quick else 300.0
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (outcome,), latency, cpu = _run_sessions(1, duration, root)
        missed = _missed_percent(outcome)
        jitter = outcome.jitter_ms
        p99 = float(np.percentile(latency, 99))
        figures = [
            Figure(
                SECTION,
                f"tick jitter p50 ({duration:.0f} s at {TICK_HZ} Hz)",
                float(np.percentile(jitter, 50)),
                "ms",
            ),
            Figure(SECTION, "tick jitter p99", float(np.percentile(jitter, 99)), "ms"),
            Figure(SECTION, "missed ticks", missed, "%", target="< 1%", met=missed < 1.0),
            Figure(SECTION, "gaze -> scene update p50", float(np.percentile(latency, 50)), "ms"),
            Figure(SECTION, "gaze -> scene update p99", p99, "ms", target="< 15 ms", met=p99 < 15.0),
            Figure(SECTION, "CPU (one session, % of one core)", 100.0 * cpu, "%"),
        ]
        held = 0
        for n in (1, 2, 3, 4, 5, 6):
            outcomes, lat, cpu_n = _run_sessions(n, 5.0 if quick else 30.0, root)
            worst = max(_missed_percent(o) for o in outcomes)
            p99_n = float(np.percentile(lat, 99))
            figures += [
                Figure(SECTION, f"{n} sessions: worst missed ticks", worst, "%"),
                Figure(SECTION, f"{n} sessions: gaze -> scene update p99", p99_n, "ms"),
                Figure(SECTION, f"{n} sessions: CPU (% of one core)", 100.0 * cpu_n, "%"),
            ]
            if worst >= 1.0 or p99_n >= 15.0:
                break
            held = n
        figures.append(
            Figure(
                SECTION, "concurrent sessions holding 90 Hz", held, "sessions", target=">= 4", met=held >= 4
            )
        )
    return figures
