"""What the experimenter's scenes (VR and brace) share: the Start / Stop buttons, the notice under
them, and sending a node's visibility only when it changes.

The buttons only call what the interface layer gives them (a scene knows no database): Start returns
a message when it started nothing, which the notice shows.
"""

from __future__ import annotations

from collections.abc import Callable

import viser

StartCallback = Callable[[], str | None]  # starts the next trial; returns why it did not, or None


def set_visible(handle: viser.SceneNodeHandle, visible: bool) -> None:
    """Assign visibility only on a change: every assignment runs viser's attribute hook first."""
    if handle.visible != visible:
        handle.visible = visible


class TrialButtons:
    """Start between trials, Stop during one; mixed into a scene that has these attributes."""

    server: viser.ViserServer
    start: viser.GuiButtonHandle
    stop: viser.GuiButtonHandle
    notice: viser.GuiMarkdownHandle
    on_start: StartCallback | None
    on_stop: Callable[[], None] | None
    _running: bool

    def say(self, message: str) -> None:
        """Show `message` under the buttons ("" clears it)."""
        if self.notice.content != message:
            self.notice.content = message
            self.server.flush()

    def close(self) -> None:
        """Stop the server and free its port."""
        self.server.stop()

    def _set_running(self, running: bool) -> None:
        """Enable the buttons for a running trial or for none; a new trial clears the last notice."""
        if running == self._running:
            return
        self._running = running
        self.start.disabled = running or self.on_start is None
        self.stop.disabled = not running or self.on_stop is None
        self._running_changed(running)
        if running and self.notice.content:
            self.notice.content = ""

    def _running_changed(self, running: bool) -> None:
        """A scene's own buttons that follow the trial."""

    def _start_clicked(self) -> None:
        if self.on_start is not None:
            self.say(self.on_start() or "")

    def _stop_clicked(self) -> None:
        if self.on_stop is not None:
            self.on_stop()
