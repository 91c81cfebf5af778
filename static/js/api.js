// The dashboard's one shared module: REST calls with the experimenter's token, errors shown with the
// API's reason (never a silent failure), the page header, and small DOM helpers.
//
// The token from POST /api/v1/auth/token lives in sessionStorage: it is gone when the tab closes,
// and every request sends it as a bearer header.

export const API = "/api/v1";
const TOKEN_KEY = "neckstudy.token";
const USER_KEY = "neckstudy.user";

export class ApiError extends Error {
  constructor(status, reason, path) {
    super(reason);
    this.status = status;
    this.reason = reason;
    this.path = path;
  }

  /** A 404 from the router itself: the endpoint does not exist on this server (yet). */
  get missingEndpoint() {
    return this.status === 404 && this.reason === "Not Found";
  }
}

export const token = () => sessionStorage.getItem(TOKEN_KEY);

/** The signed-in experimenter ({username, is_admin}) as GET /auth/me gave it at sign-in. */
export const currentUser = () => JSON.parse(sessionStorage.getItem(USER_KEY) || "null");

export function signIn(accessToken, user) {
  sessionStorage.setItem(TOKEN_KEY, accessToken);
  sessionStorage.setItem(USER_KEY, JSON.stringify(user));
}

function forget() {
  sessionStorage.removeItem(TOKEN_KEY);
  sessionStorage.removeItem(USER_KEY);
}

function toSignIn() {
  const next = location.pathname + location.search;
  location.assign(`/signin?next=${encodeURIComponent(next)}`);
}

/** Send the visitor to the sign-in page unless a token is kept; true when signed in. */
export function requireSignIn() {
  if (token()) return true;
  toSignIn();
  return false;
}

/** The reason the API gave: its `detail` text, or each validation error with its field. */
async function reasonOf(response) {
  const text = await response.text();
  try {
    const detail = JSON.parse(text).detail;
    if (typeof detail === "string") return detail;
    if (Array.isArray(detail)) {
      return detail.map((e) => `${(e.loc || []).filter((p) => p !== "body").join(".") || "request"}: ${e.msg}`).join("\n");
    }
    if (detail !== undefined) return JSON.stringify(detail);
  } catch {
    // not JSON: fall through to the text
  }
  return text.trim() || `${response.status} ${response.statusText}`;
}

let keyCounter = 0;
/** A fresh Idempotency-Key: a retried request then changes nothing twice. */
export const idempotencyKey = (what) => `${what}-${Date.now().toString(36)}-${(keyCounter++).toString(36)}-${Math.random().toString(36).slice(2, 8)}`;

/**
 * Call the REST API: `path` is under /api/v1 unless `base` says otherwise ("" for the pages' routes).
 *
 * Options: method, body (sent as JSON), headers, raw (return the Response), auth (false: no token,
 * and a 401 is an ordinary error instead of a trip to the sign-in page), key (Idempotency-Key).
 * Throws ApiError with the API's reason for every non-2xx answer and for an unreachable server.
 */
export async function api(path, { method = "GET", body, headers = {}, raw = false, auth = true, key, base = API } = {}) {
  const url = base + path;
  const sent = { ...headers };
  if (auth && token()) sent.Authorization = `Bearer ${token()}`;
  if (body !== undefined) sent["Content-Type"] = "application/json";
  if (key) sent["Idempotency-Key"] = key;
  let response;
  try {
    response = await fetch(url, { method, headers: sent, body: body === undefined ? undefined : JSON.stringify(body) });
  } catch (error) {
    throw new ApiError(0, `the server cannot be reached (${error.message})`, url);
  }
  if (response.status === 401 && auth) {
    forget();
    toSignIn();
    throw new ApiError(401, "signed out: please sign in again", url);
  }
  if (!response.ok) throw new ApiError(response.status, await reasonOf(response), url);
  if (raw) return response;
  if (response.status === 204) return null;
  return response.json();
}

// Messages -------------------------------------------------------------------------------------

function messages() {
  let box = document.getElementById("messages");
  if (!box) {
    box = el("div", { id: "messages", "aria-live": "assertive" });
    document.body.append(box);
  }
  return box;
}

const shown = new Map(); // text -> element: a repeated failure (a poll) is shown once

/** Show a message; kind "error" stays until closed, others fade after a few seconds. */
export function notify(text, kind = "info") {
  if (shown.has(text)) return shown.get(text);
  const close = el("button", { type: "button", "aria-label": "close", onclick: () => remove() }, "×");
  const item = el("div", { class: `message ${kind}`, role: kind === "error" ? "alert" : "status" }, el("div", { class: "text" }, text), close);
  const remove = () => {
    item.remove();
    shown.delete(text);
  };
  shown.set(text, item);
  messages().append(item);
  if (kind !== "error") setTimeout(remove, 4000);
  return item;
}

/** Show a failed request: what was being done, and the API's reason. */
export function showError(error, doing) {
  const reason = error instanceof ApiError ? error.reason : String(error?.message ?? error);
  const status = error instanceof ApiError && error.status ? ` (${error.status})` : "";
  return notify(doing ? `${doing} failed${status}: ${reason}` : `${reason}${status}`, "error");
}

/** Run `action` (async); a failure is shown, never swallowed. Returns its result or undefined. */
export async function attempt(doing, action) {
  try {
    return await action();
  } catch (error) {
    showError(error, doing);
    return undefined;
  }
}

// Page chrome ----------------------------------------------------------------------------------

const PAGES = [
  ["/", "Home"],
  ["/studies", "Studies"],
  ["/participants", "Participants"],
  ["/runner", "Session runner"],
  ["/results", "Results"],
  ["/funnel", "Funnel"],
];

/** The header: brand, navigation (the current page marked) and the signed-in user with sign-out. */
export function renderHeader() {
  const nav = el(
    "nav",
    { "aria-label": "pages" },
    ...PAGES.map(([href, text]) => el("a", { href, "aria-current": href === location.pathname ? "page" : null }, text)),
  );
  const user = currentUser();
  const who = el(
    "div",
    { class: "who" },
    el("span", { id: "who" }, user ? `${user.username}${user.is_admin ? " (admin)" : ""}` : ""),
    el("button", { type: "button", id: "sign-out", onclick: signOut }, "Sign out"),
  );
  document.body.prepend(el("header", { class: "top" }, el("a", { class: "brand", href: "/" }, "neckstudy"), nav, who));
}

async function signOut() {
  try {
    await api("/auth/logout", { method: "POST" });
  } catch (error) {
    // The token is dropped from this tab either way; the reason is shown on the sign-in page.
    sessionStorage.setItem("neckstudy.signout-error", error.reason ?? String(error));
  }
  forget();
  location.assign("/signin");
}

/** Mark the page ready (its first data shown): the browser tests time this beside navigation timing. */
export function pageReady() {
  if (document.body.dataset.ready) return;
  window.__readyAt = performance.now();
  document.body.dataset.ready = "true";
}

// Helpers --------------------------------------------------------------------------------------

/** A DOM element: attributes (on* are listeners; null/false skipped) and children (text or nodes). */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [name, value] of Object.entries(attrs)) {
    if (value === null || value === undefined || value === false) continue;
    if (name.startsWith("on")) node.addEventListener(name.slice(2), value);
    else if (value === true) node.setAttribute(name, "");
    else node.setAttribute(name, value);
  }
  node.append(...children.flat().filter((c) => c !== null && c !== undefined && c !== false));
  return node;
}

export const $ = (selector, root = document) => root.querySelector(selector);

/** A table from column headers and rows of cells (text or nodes); numbers right-aligned. */
export function table(headers, rows, { numeric = [] } = {}) {
  const cls = (i) => (numeric.includes(i) ? "num" : null);
  return el(
    "div",
    { class: "table-wrap" },
    el(
      "table",
      {},
      el("thead", {}, el("tr", {}, ...headers.map((h, i) => el("th", { class: cls(i), scope: "col" }, h)))),
      el("tbody", {}, ...rows.map((r) => el("tr", {}, ...r.map((c, i) => el("td", { class: cls(i) }, c ?? ""))))),
    ),
  );
}

export const badge = (text, kind = text) => el("span", { class: `badge ${kind}` }, text);

export const when = (iso) => (iso ? new Date(iso).toLocaleString() : "");

export const query = (name) => new URLSearchParams(location.search).get(name);

/** An object URL of an authenticated resource (images cannot send the bearer header themselves). */
export async function blobUrl(path, options = {}) {
  const response = await api(path, { ...options, raw: true });
  return URL.createObjectURL(await response.blob());
}

/** Download an authenticated resource under the server's file name. */
export async function download(path, fallbackName) {
  const response = await api(path, { raw: true });
  const disposition = response.headers.get("content-disposition") || "";
  const name = /filename="?([^";]+)"?/.exec(disposition)?.[1] || fallbackName;
  const url = URL.createObjectURL(await response.blob());
  const link = el("a", { href: url, download: name, hidden: true });
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
  return name;
}

/**
 * Run `tick` now and then every `ms` while the tab is visible; a failing tick is shown (once per
 * reason) and polling goes on. Returns a function that stops it.
 */
export function poll(tick, ms, doing) {
  let timer = null;
  let stopped = false;
  const run = async () => {
    timer = null;
    if (stopped) return;
    if (!document.hidden) await attempt(doing, tick);
    if (!stopped) timer = setTimeout(run, ms);
  };
  run();
  return () => {
    stopped = true;
    if (timer !== null) clearTimeout(timer);
  };
}

/** Common start of every signed-in page: header, and false if the visitor must sign in first. */
export function startPage() {
  if (!requireSignIn()) return false;
  renderHeader();
  return true;
}
