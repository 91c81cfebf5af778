// Where a page's embedded 3D view connects: viser's client at /viewer/, its WebSocket through the
// server's signed-in proxy on this page's own host and port (the scenes' raw ports are loopback-only).

/** The /viewer/ URL of the scene behind `path` (e.g. /api/v1/sessions/3/viewer), signed in with `token`. */
export function viewerSrc(path, token) {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const socket = `${scheme}://${location.host}${path}?token=${encodeURIComponent(token)}`;
  return `/viewer/?websocket=${encodeURIComponent(socket)}&hideViserLogo`;
}
