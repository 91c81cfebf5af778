"""Where every scene's ViserServer listens: this machine only, whatever NECKSTUDY_HOST is.

viser's ports take no sign-in, and the experimenter's scenes start trials and stop the brace, so
they never bind a LAN interface; browsers reach them through the signed-in proxy routes on the
server's own port (app/api/routes/viewers.py).
"""

from __future__ import annotations

import viser

VIEWER_HOST = "127.0.0.1"


def loopback_server() -> viser.ViserServer:
    """A ViserServer on a free loopback port (read `get_port()`), without viser's logo or share button."""
    server = viser.ViserServer(host=VIEWER_HOST, port=0, verbose=False)
    server.gui.configure_theme(show_logo=False, show_share_button=False)
    return server
