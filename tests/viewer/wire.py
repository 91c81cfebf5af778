"""Test helpers for the viewers: the raw client (from the app), its GUI as received, a polling wait."""

from __future__ import annotations

import time
from typing import Any

import msgspec
from viser._messages import GuiUpdateMessage

from app.viewer.wire_client import RawClient, decode, message_types

__all__ = ["RawClient", "click", "decode", "gui_by_label", "markdown", "message_types", "wait_for"]


def wait_for(condition, timeout: float = 10.0, what: str = "condition") -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def _messages(client: RawClient) -> list[dict[str, Any]]:
    """Every message received so far, as msgpack dicts (raw array buffers left out)."""
    out = []
    for raw in list(client.received):
        size = int.from_bytes(raw[:8], "little")
        inner = decode(raw)[:size]
        out += msgspec.msgpack.decode(inner)["messages"]
    return out


def gui_state(client: RawClient) -> dict[str, dict[str, Any]]:
    """The GUI the client was sent, replayed: uuid -> current props (label, disabled, _markdown...)."""
    state: dict[str, dict[str, Any]] = {}
    for message in _messages(client):
        if message["type"] == "GuiUpdateMessage" and message["uuid"] in state:
            state[message["uuid"]].update(message["updates"])
        elif message["type"].startswith("Gui") and isinstance(message.get("props"), dict):
            state[message["uuid"]] = {"type": message["type"], "uuid": message["uuid"], **message["props"]}
    return state


def gui_by_label(client: RawClient, label: str) -> dict[str, Any] | None:
    """The current props of the GUI element labelled `label`, None if none was sent."""
    return next((props for props in gui_state(client).values() if props.get("label") == label), None)


def markdown(client: RawClient) -> list[str]:
    """The panel's markdown blocks, in their order."""
    blocks = [p for p in gui_state(client).values() if p["type"] == "GuiMarkdownMessage"]
    return [p["_markdown"] for p in sorted(blocks, key=lambda p: p["order"])]


def click(client: RawClient, label: str) -> None:
    """Press the button labelled `label`, as the browser does."""
    button = gui_by_label(client, label)
    assert button is not None, f"no button {label!r} was sent"
    client.send(GuiUpdateMessage(uuid=button["uuid"], updates={"value": True}))
