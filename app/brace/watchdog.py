"""The watchdog: stops the brace (zero velocity) when the loop can no longer be trusted to move it.

Triggers: gaze older than `stale_after_s` (the controller would steer on an old view), a controller
output that is not finite, a device fault, and the emergency stop. A trip is latched: `stopped` stays
True, and the loop commands zero, until `reset()`, so a trigger that clears by itself (gaze resuming)
never restarts the brace without a person deciding to.
"""

from __future__ import annotations

import math

from app.brace.envelope import SafetyEvent

__all__ = ["SafetyEvent", "Watchdog"]


class Watchdog:
    """Decides, each tick, whether the brace must stop; latched until `reset()`."""

    def __init__(self, stale_after_s: float = 0.1) -> None:
        if not (math.isfinite(stale_after_s) and stale_after_s > 0.0):
            raise ValueError(f"stale_after_s must be positive and finite, got {stale_after_s}")
        self.stale_after_s = stale_after_s
        self.stopped = False
        self._active: set[str] = set()  # triggers already reported and still present
        self._clock = 0.0  # the last finite t, the time of events raised at a non-finite t

    def check(
        self, t: float, last_gaze_t: float | None, controller_ok: bool, device_fault: str | None
    ) -> SafetyEvent | None:
        """The reason to stop the brace now, or None; command zero whenever `stopped` is True.

        Args:
            t: now, seconds since the trial started (the loop's monotonic clock).
            last_gaze_t: when the newest gaze sample arrived on the same clock; None if none has yet
                (stale once t > stale_after_s).
            controller_ok: False if the controller returned a non-finite value this tick.
            device_fault: the device's fault, or None.

        Returns:
            The event of a trigger that has just appeared (one per tick; a second simultaneous trigger
            is returned on the next tick), or None. A trigger that persists is reported once, at its
            onset, while `stopped` latches.
        """
        if math.isfinite(t):
            self._clock = t
        present = self._triggers(t, last_gaze_t, controller_ok, device_fault)
        self._active &= set(present)  # a trigger that cleared is reported again if it returns
        if present:
            self.stopped = True
        for kind, detail in present.items():
            if kind not in self._active:
                self._active.add(kind)
                return SafetyEvent(self._clock, kind, detail)
        return None

    def estop(self, t: float, who: str) -> SafetyEvent:
        """Emergency stop by `who` (an experimenter's name, "api", ...): latched like any trip."""
        if math.isfinite(t):
            self._clock = t
        self.stopped = True
        return SafetyEvent(self._clock, "estop", f"emergency stop by {who}")

    def reset(self) -> None:
        """Release the latch (a person's decision); a trigger still present trips it again next check."""
        self.stopped = False
        self._active.clear()

    def _triggers(
        self, t: float, last_gaze_t: float | None, controller_ok: bool, device_fault: str | None
    ) -> dict[str, str]:
        """kind -> detail of every stop condition present now, the most serious first."""
        present: dict[str, str] = {}
        if device_fault is not None:
            present["device_fault"] = f"device fault: {device_fault}"
        if not controller_ok:
            present["non_finite"] = "the controller returned a non-finite value"
        stale = self._stale(t, last_gaze_t)
        if stale is not None:
            present["stale_gaze"] = stale
        return present

    def _stale(self, t: float, last_gaze_t: float | None) -> str | None:
        """Why the gaze cannot be shown fresh, or None; a gaze time ahead of now by more than the
        window is a clock fault, not fresh gaze."""
        limit_ms = self.stale_after_s * 1e3
        if last_gaze_t is None:
            return (
                None if t <= self.stale_after_s else f"no gaze for {t * 1e3:.0f} ms (limit {limit_ms:.0f} ms)"
            )
        age = t - last_gaze_t
        if not math.isfinite(age):
            return f"gaze age unknown (t={t}, last gaze at {last_gaze_t}): cannot show it fresh"
        if age > self.stale_after_s:
            return f"gaze {age * 1e3:.0f} ms old (limit {limit_ms:.0f} ms)"
        if age < -self.stale_after_s:
            return f"gaze stamped {-age * 1e3:.0f} ms in the future: clocks disagree"
        return None
