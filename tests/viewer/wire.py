"""Test helpers for the viewers: the raw client (from the app) and a polling wait."""

from __future__ import annotations

import time

from app.viewer.wire_client import RawClient, decode, message_types

__all__ = ["RawClient", "decode", "message_types", "wait_for"]


def wait_for(condition, timeout: float = 10.0, what: str = "condition") -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)
