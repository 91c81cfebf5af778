"""Live exo loop: the 50 Hz brace loop with a simulated participant, the brace viewer and its stream.

One exo session as the server runs it: `SessionRuntime` with the simulated wall searcher, the
shipped `mlp` controller, the simulated brace (30 ms lag) behind the envelope and the watchdog, the
FK network, the brace's LSL outlet, and the brace viewer (`attach_brace_scene`) with a raw client
in a child process (as a browser is; see app/bench/live.py). Measures, over one trial of
`seconds` (5 minutes by default): loop-period jitter, missed ticks, gaze sample -> device command
latency (the sample is taken in the tick, so this is the loop's own delay from gaze to brace) and
the process's CPU. Baseline, in the same process: an idle pacer at 50 Hz for up to 60 s (the
machine's own wake-up jitter and missed ticks, whatever else runs on it), and the loop body
unpaced (its cost per tick).

`neckstudy bench --section exo` runs 5 minutes (`--quick`: 20 s); `python -m app.bench.exo
--seconds N` any length.
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from app.api.live_exo import make_brace
from app.api.live_state import attach_brace_scene
from app.bench.figures import Figure, format_table
from app.bench.live import _browsers
from app.controllers.registry import load
from app.gaze.sources.simulated_wall import SimulatedWallSearcher
from app.runtime.exo_loop import EXO_HZ, SIMULATED_DWELL_S, ExoOutcome, ExoTrialSpec, run_exo_trial
from app.runtime.manager import SessionRuntime
from app.runtime.pacing import Pacer

SECTION = "exo"
CONTROLLER = "mlp"
UNPACED_TICKS = 1500  # 30 s of task time, as fast as it goes


def _spec(seconds: float, speed: float = 1.0) -> ExoTrialSpec:
    """A comparison trial of `seconds` for the bench's simulated participant."""
    return ExoTrialSpec(
        seed=5,
        duration_s=seconds,
        kind="comparison",
        participant="BENCH",
        index=0,
        label="A",
        controller_name=CONTROLLER,
        dwell_s=SIMULATED_DWELL_S,
        speed=speed,
    )


def _live_trial(seconds: float, root: Path) -> tuple[ExoOutcome, float]:
    """One real-time trial on a session runtime with its viewer and a client; (outcome, CPU fraction)."""
    runtime = SessionRuntime(
        session_id=0,
        source=SimulatedWallSearcher(seed=5),
        recording_root=root,
        brace=make_brace("simulated", session_id=0),
    )
    try:
        port = attach_brace_scene(runtime)["experimenter"]
        with _browsers([port]):
            time.sleep(0.5)  # the client's handshake
            done: list[ExoOutcome] = []
            cpu0, wall0 = time.process_time(), time.perf_counter()
            runtime.start(0, _spec(seconds), load(CONTROLLER), lambda _id, o: done.append(o))
            runtime.wait()
            cpu = (time.process_time() - cpu0) / (time.perf_counter() - wall0)
    finally:
        runtime.close()
    return done[0], cpu


def _idle_pacer(seconds: float) -> tuple[np.ndarray, float]:
    """Jitter (ms) and missed ticks (%) of a pacer at 50 Hz with nothing to do: the machine's share."""
    pacer = Pacer(EXO_HZ, stop=threading.Event())
    n = int(seconds * EXO_HZ)
    for _ in pacer.ticks(n):
        pass
    return pacer.jitter_ms(), 100.0 * pacer.missed / n


def _unpaced_us(root: Path) -> float:
    """Mean wall time per tick (µs) of the loop body run as fast as it goes (no viewer)."""
    brace = make_brace("simulated", session_id=1, stream=False)
    try:
        spec = _spec(UNPACED_TICKS / EXO_HZ, speed=1e6)
        t0 = time.perf_counter()
        outcome = run_exo_trial(
            spec,
            source=SimulatedWallSearcher(seed=6),
            controller=load(CONTROLLER),
            brace=brace,
            stop=threading.Event(),
            recording_root=root,
        )
        return (time.perf_counter() - t0) / outcome.ticks * 1e6
    finally:
        brace.close()


def measure(seconds: float) -> list[Figure]:
    """The section's figures for one live trial of `seconds`, with the baselines."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        outcome, cpu = _live_trial(seconds, root)
        idle, idle_missed = _idle_pacer(min(seconds, 60.0))
        body = _unpaced_us(root)
    jitter, latency = outcome.jitter_ms, outcome.latency_ms
    missed = 100.0 * outcome.missed / max(outcome.ticks + outcome.missed, 1)
    p99 = float(np.percentile(latency, 99))
    return [
        Figure(
            SECTION,
            f"loop jitter p50 ({seconds:.0f} s at {EXO_HZ:.0f} Hz; baseline: idle pacer)",
            float(np.percentile(jitter, 50)),
            "ms",
            baseline=float(np.percentile(idle, 50)),
        ),
        Figure(
            SECTION, "loop jitter p99", float(np.percentile(jitter, 99)), "ms", float(np.percentile(idle, 99))
        ),
        Figure(SECTION, "missed ticks", missed, "%", baseline=idle_missed, target="< 0.5%", met=missed < 0.5),
        Figure(SECTION, "gaze -> device command p50", float(np.percentile(latency, 50)), "ms"),
        Figure(SECTION, "gaze -> device command p99", p99, "ms", target="< 5 ms", met=p99 < 5.0),
        Figure(SECTION, "CPU (one exo session with its viewer, % of one core)", 100.0 * cpu, "%"),
        Figure(SECTION, "loop body per tick, unpaced (no viewer)", body, "us"),
        Figure(SECTION, "symbols found by the simulated participant", outcome.found, "symbols"),
        Figure(SECTION, "safety events", len(outcome.safety_events), "events"),
    ]


def run(quick: bool) -> list[Figure]:
    """`neckstudy bench --section exo`: 5 minutes, or 20 s with `--quick`."""
    return measure(20.0 if quick else 300.0)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=300.0, help="length of the measured trial")
    print(format_table(measure(parser.parse_args().seconds)))
