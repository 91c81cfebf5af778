// The session runner: one participant's session, step by step.
//
// With a gaze source attached (POST /sessions/{id}/live) a trial runs on the server's live loop
// (POST /trials/{id}/run) and its score is stored when it ends; without one, the trial is started
// by hand (POST /trials/{id}/start), timed here and its score entered (exo: the "found" count).
// Everything the page shows comes from the API; every action is one request, sent with an
// Idempotency-Key, and a refused one is shown with the API's reason.
import {
  $,
  API,
  ApiError,
  api,
  attempt,
  badge,
  blobUrl,
  el,
  idempotencyKey,
  notify,
  pageReady,
  query,
  showError,
  startPage,
  table,
  token,
  when,
} from "/static/js/api.js";
import { participantToken, rememberParticipantToken, stepText, taskName } from "/static/js/session.js";
import { viewerSrc } from "/static/js/viewer.js";

const EXO_MAX_SCORE = 48; // a symbol-wall trial's default maximum: every symbol on the wall
const FAST_POLL_MS = 300; // while a live trial runs
const SLOW_POLL_MS = 1500;
const SAFETY_POLL_MS = 2000;

const sessionId = Number(query("session")) || null;
const speedKey = `neckstudy.speed.${sessionId}`;
// The live view renders the 3D scene in the browser; a weak laptop or tablet may hide it.
const VIEW_HIDDEN_KEY = "neckstudy.live-view-hidden";

const state = {
  session: null,
  study: null,
  live: null, // GET /sessions/{id}/live, null while no source is attached
  speed: Number(sessionStorage.getItem(speedKey)) || 1,
  run: null, // {trialId, mode: "live" | "manual", endsAt: epoch ms, kind}
  leadIn: null, // {trialId, endsAt}
  busy: false,
  stepKey: null, // the step last rendered: audit and trials are reloaded when it changes
  audit: [],
  lastAnswered: null, // the comparison an undo withdraws
  found: new Map(), // trial id -> count of a trial run by hand (a live trial's count is the server's)
  missing: new Set(), // endpoints this server lacks so far ("found", "estop", "safety")
  request: null, // exo: the symbol to read aloud, as the last "found" answer gave it
  scoreFor: null, // trial id whose score is being entered
  lastTrial: null, // exo: the trial whose safety events are shown (the running one, else the last)
  safetyAt: 0,
};

const isExo = () => state.study?.layer === "exo";
const step = () => state.session?.next;
const pendingTrial = () => (step()?.kind === "trial" && step().trial.status === "pending" ? step().trial : null);
const runningTrial = () => (step()?.kind === "trial" && step().trial.status === "running" ? step().trial : null);

/** One action at a time: a double press must not send two different requests. */
async function act(doing, action) {
  if (state.busy) return undefined;
  state.busy = true;
  render();
  try {
    return await action();
  } catch (error) {
    showError(error, doing);
    return undefined;
  } finally {
    state.busy = false;
    await attempt("Refreshing the session", refresh);
  }
}

// Reading the server ---------------------------------------------------------------------------

async function readLive() {
  try {
    return await api(`/sessions/${sessionId}/live`);
  } catch (error) {
    if (error instanceof ApiError && error.status === 404) return null; // no source attached
    throw error;
  }
}

/** When a trial started, from the audit trail (the page may not be the one that started it). */
function startedAt(trialId) {
  const event = state.audit.findLast((e) => e.kind === "trial.started" && e.payload.trial === trialId);
  return event ? Date.parse(event.at) : Date.now();
}

/** The comparison whose answer an undo withdraws: answered and not undone since, newest first. */
function lastAnswered(audit) {
  const open = [];
  for (const e of audit) {
    if (e.kind === "comparison.answered") open.push(e.payload.comparison);
    if (e.kind === "comparison.undone" && open.includes(e.payload.comparison)) open.splice(open.lastIndexOf(e.payload.comparison), 1);
  }
  return open.at(-1) ?? null;
}

async function refresh() {
  const [session, live] = await Promise.all([api(`/sessions/${sessionId}`), readLive()]);
  state.session = session;
  state.live = live;
  const key = JSON.stringify([session.next, session.status, live?.running_trial]);
  if (key !== state.stepKey) {
    state.stepKey = key;
    await Promise.all([loadAudit(), loadTrials()]);
  }
  syncRun();
  render();
}

async function loadAudit() {
  state.audit = await api(`/sessions/${sessionId}/audit`);
  state.lastAnswered = lastAnswered(state.audit);
  $("#audit").replaceChildren(
    table(
      ["When", "Who", "What", "Details"],
      state.audit
        .slice()
        .reverse()
        .map((e) => [when(e.at), e.actor, e.kind, JSON.stringify(e.payload)]),
    ),
  );
}

async function loadTrials() {
  const code = state.session.participant;
  const rows = (await api(`/studies/${state.session.study_id}/export/trials?participant=${encodeURIComponent(code)}`)).filter(
    (r) => r.session_id === sessionId && r.status !== "pending",
  );
  $("#trials").replaceChildren(
    rows.length
      ? table(
          ["Task", "Trial", "Label", "Status", "Score"],
          rows.map((r) => [
            taskName(r.task),
            r.kind === "familiarization" ? "familiarization" : `comparison ${r.comparison_index + 1}`,
            r.label ?? "",
            badge(r.voided ? "withdrawn" : r.status, r.voided ? "warn" : r.status),
            r.score === null ? "" : `${+r.score.toFixed(2)} / ${+r.max_score.toFixed(2)}`,
          ]),
          { numeric: [4] },
        )
      : el("p", { class: "muted" }, "None yet."),
  );
}

/** Reconcile the page's idea of the running trial with the server's. */
function syncRun() {
  const liveTrial = state.live?.running_trial ?? null;
  const trial = runningTrial();
  if (liveTrial !== null) {
    if (state.run?.trialId !== liveTrial) {
      const duration = trial?.id === liveTrial ? trial.duration_s : 0;
      state.run = { trialId: liveTrial, mode: "live", endsAt: startedAt(liveTrial) + (1000 * duration) / state.speed, kind: trial?.kind };
    }
    // Stored already (the session moved on) while the runtime winds down: the next start waits for it.
    state.run.ending = trial?.id !== liveTrial;
  } else if (trial !== null) {
    if (state.run?.trialId !== trial.id || state.run.mode !== "manual") {
      state.run = { trialId: trial.id, mode: "manual", endsAt: startedAt(trial.id) + 1000 * trial.duration_s, kind: trial.kind };
    }
  } else {
    state.run = null;
  }
  if (state.run) state.lastTrial = state.run.trialId;
  if (state.scoreFor !== null && trial?.id !== state.scoreFor) state.scoreFor = null;
}

// Actions --------------------------------------------------------------------------------------

function start() {
  const trial = pendingTrial();
  if (!trial || (state.run && !state.run.ending) || state.leadIn || state.busy) return;
  const lead = Math.max(0, Number($("#lead-in").value) || 0);
  sessionStorage.setItem("neckstudy.lead-in", String(lead));
  if (lead > 0 || state.run) {
    state.leadIn = { trialId: trial.id, endsAt: Date.now() + 1000 * lead };
    render();
  } else {
    launch(trial);
  }
}

function launch(trial) {
  state.leadIn = null;
  $("#estop-status").hidden = true; // a new trial: the last stop's notice is in the audit trail
  return act("Starting the trial", async () => {
    const live = state.live !== null;
    await api(`/trials/${trial.id}/${live ? "run" : "start"}`, { method: "POST", key: idempotencyKey(`start-${trial.id}`) });
    const wall = (1000 * trial.duration_s) / (live ? state.speed : 1);
    state.run = { trialId: trial.id, mode: live ? "live" : "manual", endsAt: Date.now() + wall, kind: trial.kind };
  });
}

function stop() {
  if (state.leadIn) {
    state.leadIn = null;
    notify("Start cancelled");
    render();
    return;
  }
  const run = state.run;
  if (!run || run.ending) return;
  act("Stopping the trial", async () => {
    if (run.mode === "live") await api(`/sessions/${sessionId}/live/stop`, { method: "POST" });
    else await api(`/trials/${run.trialId}/abort`, { method: "POST", body: { reason: "stopped by the experimenter" }, key: idempotencyKey(`abort-${run.trialId}`) });
    notify("Trial stopped: it is repeated next");
  });
}

/** The exo runtime's proposal for a trial whose finds the experimenter counted: {found, max_score}. */
const proposal = (trialId) => state.audit.findLast((e) => e.kind === "trial.score_proposed" && e.payload.trial === trialId)?.payload;

/**
 * A trial run by hand ends (or a live exo trial whose finds were counted by the button, which waits
 * for its score): familiarization needs nothing, a comparison trial needs its score.
 */
function endManual() {
  const trial = runningTrial();
  if (!trial || state.run?.mode !== "manual") return;
  state.run.ended = true; // the timer asks once; "End now" may ask again
  if (trial.kind !== "comparison") {
    act("Ending the familiarization", () => api(`/trials/${trial.id}/finish`, { method: "POST", body: {}, key: idempotencyKey(`finish-${trial.id}`) }));
    return;
  }
  if (state.scoreFor === trial.id) return;
  state.scoreFor = trial.id;
  const proposed = proposal(trial.id);
  if (isExo()) {
    $("#score").value = String(proposed?.found ?? state.found.get(trial.id) ?? 0);
    $("#max-score").value = String(proposed?.max_score ?? EXO_MAX_SCORE);
  } else {
    $("#score").value = "";
  }
  render();
  $("#score").focus();
  $("#score").select();
}

function saveScore(event) {
  event.preventDefault();
  const trialId = state.scoreFor;
  if (trialId === null) return;
  const body = { score: Number($("#score").value), max_score: Number($("#max-score").value) };
  act("Saving the score", async () => {
    await api(`/trials/${trialId}/finish`, { method: "POST", body, key: idempotencyKey(`finish-${trialId}`) });
    state.scoreFor = null;
    $("#score").blur();
  });
}

function answer(which) {
  const s = step();
  if (s?.kind !== "answer" || (which === "none" && !state.study.protocol_snapshot.comparison.allow_no_preference)) return;
  act("Recording the answer", async () => {
    await api(`/comparisons/${s.comparison.id}/answer`, { method: "POST", body: { answer: which }, key: idempotencyKey(`answer-${s.comparison.id}`) });
    const label = { first: s.comparison.first_label, second: s.comparison.second_label, none: "no preference" }[which];
    notify(`Answer recorded: ${label}`, "ok");
  });
}

function undo() {
  if (state.run || state.leadIn) return;
  act("Undoing the last answer", async () => {
    const body = state.lastAnswered === null ? {} : { comparison_id: state.lastAnswered };
    await api(`/sessions/${sessionId}/undo`, { method: "POST", body, key: idempotencyKey(`undo-${state.lastAnswered}`) });
    notify("The last answer was withdrawn (recorded in the audit trail); ask again", "ok");
  });
}

/**
 * "Found": a live exo trial counts on the server (which moves the wall to the next request); a
 * trial run by hand, or a server without the endpoint, counts here and the count becomes the score.
 */
function found() {
  const trial = runningTrial();
  if (!isExo() || !trial || state.busy || state.scoreFor !== null) return;
  if (state.run?.mode !== "live" || state.missing.has("found")) {
    state.found.set(trial.id, (state.found.get(trial.id) ?? 0) + 1);
    render();
    return;
  }
  act("Counting the found symbol", async () => {
    try {
      const body = await api(`/trials/${trial.id}/found`, { method: "POST", key: idempotencyKey(`found-${trial.id}`) });
      state.found.set(trial.id, body.found);
      if (body.request_text !== undefined) state.request = body.request_text;
    } catch (error) {
      if (!(error instanceof ApiError && error.missingEndpoint)) throw error;
      state.missing.add("found");
      state.found.set(trial.id, (state.found.get(trial.id) ?? 0) + 1);
    }
  });
}

/**
 * EMERGENCY STOP. The server's stop first; if it cannot be reached or this server has none, the
 * running trial is stopped by the ordinary routes, and the page says so in red either way. Never
 * queued behind another request in flight (no `act`): it is sent at once, whatever else runs.
 */
async function emergencyStop() {
  const status = $("#estop-status");
  const say = (text) => {
    status.textContent = text;
    status.hidden = false;
  };
  say("EMERGENCY STOP sent…");
  try {
    const stopped = await api(`/sessions/${sessionId}/live/estop`, { method: "POST" });
    const trial = stopped.running_trial === null ? "no trial was running" : `trial ${stopped.running_trial} ends aborted and is repeated`;
    say(`EMERGENCY STOP at ${new Date().toLocaleTimeString()}: the brace is held at zero velocity; ${trial}.`);
  } catch (error) {
    const reason = error instanceof ApiError && error.missingEndpoint ? "this server has no emergency-stop endpoint yet" : (error.reason ?? String(error));
    if (error instanceof ApiError && error.missingEndpoint) state.missing.add("estop");
    let fallback = "no trial was running";
    const run = state.run;
    try {
      if (state.leadIn) {
        state.leadIn = null;
        fallback = "the start was cancelled";
      } else if (run?.mode === "live") {
        await api(`/sessions/${sessionId}/live/stop`, { method: "POST" });
        fallback = "the live trial was stopped";
      } else if (run) {
        await api(`/trials/${run.trialId}/abort`, { method: "POST", body: { reason: "emergency stop" } });
        fallback = "the trial was aborted";
      }
    } catch (second) {
      fallback = `stopping the trial failed too: ${second.reason ?? second}`;
    }
    say(`EMERGENCY STOP not confirmed by the server (${reason}); ${fallback}. Use the brace's hardware stop if it still moves.`);
  }
  state.safetyAt = 0; // show the stop's safety event as soon as it is stored
  await attempt("Refreshing the session", refresh);
}

async function loadSafetyEvents() {
  const trialId = state.lastTrial;
  if (!isExo() || trialId === null || state.missing.has("safety") || Date.now() - state.safetyAt < SAFETY_POLL_MS) return;
  state.safetyAt = Date.now();
  try {
    const events = await api(`/trials/${trialId}/safety-events`);
    $("#safety-events").replaceChildren(
      el("p", { class: "small muted" }, `Trial ${trialId}:`),
      events.length ? table(["t (s)", "Kind", "Details"], events.map((e) => [e.t.toFixed(2), e.kind, e.detail]), { numeric: [0] }) : "none.",
    );
  } catch (error) {
    if (!(error instanceof ApiError && error.missingEndpoint)) throw error;
    state.missing.add("safety");
    $("#safety-events").textContent = "This server does not report safety events yet.";
  }
}

// Gaze source ----------------------------------------------------------------------------------

function showSourceFields() {
  const kind = $("#source").value;
  for (const node of document.querySelectorAll("[data-for]")) node.hidden = !node.dataset.for.split(" ").includes(kind);
}

/** Each layer has its own simulated participant, and an exo session also a brace. */
function showLayerFields() {
  for (const node of $("#live-form").querySelectorAll("[data-layer]")) node.hidden = node.dataset.layer !== state.study.layer;
  $("#source").value = isExo() ? "simulated_wall" : "simulated";
  showSourceFields();
}

function liveBody() {
  const kind = $("#source").value;
  const body = { source: kind };
  const text = (id) => $(id).value.trim() || undefined;
  if (kind === "simulated" || kind === "simulated_wall") {
    body.speed = Number($("#speed").value) || 1;
    body.seed = Number($("#seed").value) || 0;
  }
  if (kind === "replay") body.path = text("#replay-path");
  if (kind === "lsl" || kind === "neon") {
    body.name = text("#stream-name");
    body.stream_type = text("#stream-type");
  }
  if (kind === "lsl" || kind === "websocket") body.mirrored_x = $("#mirrored-x").checked;
  if (kind === "neon" && ["#fx", "#fy", "#cx", "#cy"].some((id) => $(id).value !== "")) {
    body.intrinsics = { fx: Number($("#fx").value), fy: Number($("#fy").value), cx: Number($("#cx").value), cy: Number($("#cy").value) };
  }
  if (isExo()) body.device = $("#device").value;
  return body;
}

function attach(event) {
  event.preventDefault();
  const body = liveBody();
  act("Attaching the gaze source", async () => {
    const live = await api(`/sessions/${sessionId}/live`, { method: "POST", body });
    state.speed = body.speed ?? 1;
    sessionStorage.setItem(speedKey, String(state.speed));
    notify(`Gaze source attached: ${live.source}${state.speed !== 1 ? ` at ${state.speed}× real time` : ""}`, "ok");
  });
}

function detach() {
  act("Detaching the gaze source", async () => {
    await api(`/sessions/${sessionId}/live`, { method: "DELETE" });
    notify("Gaze source detached");
  });
}

// Rendering ------------------------------------------------------------------------------------

const clock = (ms) => {
  const s = Math.max(0, Math.ceil(ms / 1000));
  return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, "0")}`;
};

function renderCountdown() {
  const countdown = $("#countdown");
  countdown.classList.toggle("lead", state.leadIn !== null);
  if (state.leadIn) countdown.textContent = `Starting in ${Math.max(1, Math.ceil((state.leadIn.endsAt - Date.now()) / 1000))}…`;
  else if (state.run) countdown.textContent = `${clock(state.run.endsAt - Date.now())} left${state.run.mode === "live" && state.speed !== 1 ? ` (${state.speed}×)` : ""}`;
  else countdown.textContent = "";
}

function render() {
  const s = state.session;
  if (!s) return;
  const st = s.next;
  const snap = state.study.protocol_snapshot;
  $("#session-title").textContent = `Session ${s.id} · ${s.participant}`;
  $("#session-status").replaceChildren(badge(s.status));
  $("#session-sub").textContent = `${state.study.title || state.study.name} (${state.study.layer} layer, study ${state.study.id})`;
  const taskIndex = snap.tasks.findIndex((t) => t.name === st.task);
  $("#step-progress").textContent = st.kind === "finished" ? "" : `Task ${taskIndex + 1} of ${snap.tasks.length}`;
  $("#step-task").textContent = st.kind === "finished" ? "Finished" : taskName(st.task);
  $("#step-what").textContent = st.kind === "finished" ? "" : stepText(st).split(": ").slice(1).join(": ");
  const trial = st.trial;
  const names = st.kind === "answer" ? [st.comparison.first, st.comparison.second] : [trial?.controller];
  $("#identity").hidden = !names.some(Boolean);
  $("#identity-text").textContent = st.kind === "answer" ? `first: ${names[0]}, second: ${names[1]}` : (names[0] ?? "");
  renderCountdown();
  // The state in a word, for scripts and browser tests: "trial:12:pending", "answer:3", "finished".
  const id = st.kind === "answer" ? st.comparison.id : trial?.id;
  document.body.dataset.step = [st.kind, id, trial?.status].filter((x) => x !== undefined).join(":");
  document.body.dataset.busy = state.busy ? "true" : "";

  const idle = !state.busy;
  $("#start").disabled = !idle || !pendingTrial() || (state.run !== null && !state.run.ending) || state.leadIn !== null;
  $("#start").firstChild.textContent = trial?.kind === "familiarization" ? "Start familiarization " : "Start trial ";
  $("#stop").disabled = !idle || ((state.run === null || state.run.ending) && state.leadIn === null);
  $("#end-now").hidden = state.run?.mode !== "manual" || state.scoreFor !== null;
  $("#end-now").textContent = state.run?.kind === "comparison" ? "End now, enter score" : "End familiarization";
  $("#finished").hidden = s.status !== "finished" && st.kind !== "finished";
  $("#finished-results").href = `/results?study=${s.study_id}`;

  $("#answer-panel").hidden = st.kind !== "answer";
  if (st.kind === "answer") {
    $("#first-label").textContent = st.comparison.first_label;
    $("#second-label").textContent = st.comparison.second_label;
    $("#answer-none").hidden = !snap.comparison.allow_no_preference;
    for (const b of $("#answer-panel").querySelectorAll("button")) b.disabled = !idle;
  }
  $("#score-panel").hidden = state.scoreFor === null;
  $("#score-label").textContent = trial?.label ?? "";
  $("#undo").disabled = !idle || state.lastAnswered === null || state.run !== null;
  $("#undo-what").textContent = state.lastAnswered === null ? "No answer to undo." : `Withdraws the answer to comparison #${state.lastAnswered}.`;

  // Exo.
  $("#exo-stop").hidden = !isExo();
  $("#exo-panel").hidden = !isExo();
  $("#key-space").textContent = isExo() ? "EMERGENCY STOP (exo)" : "stop the running trial (it is repeated)";
  $("#key-escape").textContent = isExo() ? "EMERGENCY STOP (exo)" : "stop the running trial / cancel the lead-in";
  $("#stop").querySelector(".key").textContent = isExo() ? "S" : "Space";
  if (isExo()) {
    const running = runningTrial();
    const live = state.run?.mode === "live";
    // The server names the request in the live view's panel; the runner shows it too once the live
    // status carries it (`request_text`).
    const request = live ? (state.live?.request_text ?? state.request) : null;
    $("#symbol-request").textContent = request || (live ? "see the live view's panel" : "—");
    $("#found").disabled = !running || !idle || state.scoreFor !== null;
    const count = live && !state.missing.has("found") ? state.live?.found : running ? state.found.get(running.id) : null;
    $("#found-count").textContent = String(count ?? 0);
    $("#found-note").hidden = !running || (live && !state.missing.has("found"));
    $("#found-note").textContent = state.missing.has("found")
      ? "Counted on this page only: the server has no found-counter endpoint yet. The count becomes the trial's score."
      : "A trial run by hand: the finds are counted on this page and become the trial's score; read the requests from the wall.";
  }

  // Live view and source.
  const live = state.live;
  $("#live-status").replaceChildren(
    live ? badge(`${live.source}${live.running_trial ? `, running trial ${live.running_trial}` : ", idle"}`, live.running_trial ? "running" : "ok") : badge("no gaze source", "warn"),
  );
  const viewer = $("#viewer");
  const port = live?.experimenter_viewer_port ?? null;
  const viewHidden = sessionStorage.getItem(VIEW_HIDDEN_KEY) === "true";
  // Through the server's signed-in proxy: the URL stays the same for a new source's scene, so the
  // scene's port (a new one per attached source) says when to load the view afresh.
  const src = port === null || viewHidden ? null : viewerSrc(`${API}/sessions/${s.id}/viewer`, token());
  const view = src === null ? null : `${port} ${src}`;
  if (view === null) {
    viewer.hidden = true;
    // Unloaded, not only hidden: a hidden viewer would keep rendering and reconnecting.
    if (viewer.dataset.view) viewer.src = "about:blank";
    delete viewer.dataset.view;
  } else if (viewer.dataset.view !== view) {
    viewer.dataset.view = view;
    viewer.src = src;
    viewer.hidden = false;
  }
  $("#viewer-none").hidden = port !== null;
  $("#viewer-off").hidden = port === null || !viewHidden;
  $("#toggle-view").hidden = port === null;
  $("#toggle-view").textContent = viewHidden ? "Show view" : "Hide view";
  $("#toggle-view").setAttribute("aria-pressed", String(viewHidden));
  $("#attach").disabled = !idle || state.run !== null || s.status !== "active";
  $("#detach").disabled = !idle || live === null || state.run !== null;
}

function tick() {
  renderCountdown();
  if (state.leadIn && Date.now() >= state.leadIn.endsAt && !state.run && !state.busy) {
    const trial = pendingTrial();
    if (trial?.id === state.leadIn.trialId) launch(trial);
    else state.leadIn = null;
  }
  if (state.run?.mode === "manual" && !state.run.ended && Date.now() >= state.run.endsAt && !state.busy) endManual();
}

async function pollLoop() {
  if (!document.hidden && !state.busy) {
    await attempt("Refreshing the session", async () => {
      await refresh();
      await loadSafetyEvents();
    });
  }
  setTimeout(pollLoop, state.run?.mode === "live" ? FAST_POLL_MS : SLOW_POLL_MS);
}

// Keyboard -------------------------------------------------------------------------------------

/** In a form field (of this page or the live view's, whose elements are not this window's Element). */
const isTyping = (event) => typeof event.target?.closest === "function" && event.target.closest("input, textarea, select") !== null;

function onKey(event) {
  if (event.ctrlKey || event.altKey || event.metaKey || event.repeat) return;
  const typing = isTyping(event);
  const key = event.key === " " ? "Space" : event.key.length === 1 ? event.key.toLowerCase() : event.key;
  let action = null;
  if (isExo() && (key === "Escape" || (key === "Space" && !typing))) action = emergencyStop;
  else if (key === "Escape") action = stop;
  else if (typing) return;
  else
    action = {
      Enter: start,
      Space: stop,
      s: isExo() ? stop : null,
      1: () => answer("first"),
      2: () => answer("second"),
      0: () => answer("none"),
      u: undo,
      f: found,
    }[key];
  if (!action) return;
  // Handled here: the focused button must not also take the key (Enter and Space press buttons).
  event.preventDefault();
  event.stopPropagation();
  action();
}

const SWALLOWED = new Set([" ", "Enter"]);
function onKeyUp(event) {
  const typing = isTyping(event);
  if (!typing && SWALLOWED.has(event.key)) event.preventDefault(); // Space presses a button on key-up
}

function listenForKeys(target) {
  target.addEventListener("keydown", onKey, true);
  target.addEventListener("keyup", onKeyUp, true);
}

// Choosing a session ---------------------------------------------------------------------------

async function showChooser() {
  $("#choose").hidden = false;
  const [studies, participants] = await Promise.all([api("/studies"), api("/participants")]);
  const preset = query("participant");
  $("#new-study").replaceChildren(...studies.map((s) => el("option", { value: s.id }, `${s.title || s.name} (${s.layer})`)));
  $("#new-participant").replaceChildren(
    el("option", { value: "" }, "Choose…"),
    ...participants.map((p) => el("option", { value: p.code, selected: p.code === preset }, p.code)),
  );
  const sessions = (await Promise.all(studies.map((s) => api(`/studies/${s.id}/sessions`).then((list) => list.map((x) => ({ ...x, study: s })))))).flat();
  const active = sessions.filter((x) => x.status === "active");
  $("#active-sessions").replaceChildren(
    active.length
      ? table(
          ["Session", "Study", "Participant", "Next", ""],
          active.map((x) => [String(x.id), x.study.title || x.study.name, x.participant, stepText(x.next), el("a", { href: `/runner?session=${x.id}` }, "Open")]),
        )
      : el("p", { class: "muted" }, "No active session."),
  );
  $("#new-session").addEventListener("submit", (event) => {
    event.preventDefault();
    attempt("Starting the session", async () => {
      const participant = $("#new-participant").value;
      if (!participant) throw new Error("choose a participant first");
      const created = await api(`/studies/${$("#new-study").value}/sessions`, { method: "POST", body: { participant }, key: idempotencyKey("session") });
      rememberParticipantToken(created.id, created.participant_token);
      location.assign(`/runner?session=${created.id}`);
    });
  });
}

async function showParticipantLink() {
  const ptoken = participantToken(sessionId);
  $("#participant-link-box").hidden = !ptoken;
  $("#participant-link-none").hidden = Boolean(ptoken);
  if (!ptoken) return;
  const link = `${location.origin}/participant/${encodeURIComponent(ptoken)}`;
  $("#participant-link").href = link;
  $("#participant-link").textContent = link;
  $("#copy-link").addEventListener("click", () =>
    attempt("Copying the link", async () => {
      await navigator.clipboard.writeText(link);
      notify("Link copied", "ok");
    }),
  );
  await attempt("Loading the QR code", async () => {
    $("#qr").src = await blobUrl(`/sessions/${sessionId}/participant-qr.svg`, { base: "", headers: { "X-Participant-Token": ptoken } });
  });
}

async function showSession() {
  $("#run").hidden = false;
  const session = await api(`/sessions/${sessionId}`);
  state.study = await api(`/studies/${session.study_id}`);
  document.title = `Session ${session.id} · neckstudy`;
  $("#lead-in").value = sessionStorage.getItem("neckstudy.lead-in") ?? "3";
  $("#ingest-url").textContent = `ws://${location.host}/api/v1/sessions/${sessionId}/ingest?token=…`;
  showLayerFields();
  $("#source").addEventListener("change", showSourceFields);
  $("#live-form").addEventListener("submit", attach);
  $("#detach").addEventListener("click", detach);
  $("#toggle-view").addEventListener("click", () => {
    sessionStorage.setItem(VIEW_HIDDEN_KEY, String(sessionStorage.getItem(VIEW_HIDDEN_KEY) !== "true"));
    render();
  });
  $("#start").addEventListener("click", start);
  $("#stop").addEventListener("click", stop);
  $("#end-now").addEventListener("click", endManual);
  $("#score-form").addEventListener("submit", saveScore);
  $("#undo").addEventListener("click", undo);
  $("#found").addEventListener("click", found);
  $("#estop").addEventListener("click", emergencyStop);
  for (const b of $("#answer-panel").querySelectorAll("button")) b.addEventListener("click", () => answer(b.dataset.answer));
  listenForKeys(window);
  // Keys pressed while the live view has the focus reach the runner too (same origin).
  $("#viewer").addEventListener("load", () => {
    try {
      listenForKeys($("#viewer").contentWindow);
    } catch (error) {
      showError(error, "Listening for shortcuts in the live view");
    }
  });
  await Promise.all([refresh(), showParticipantLink()]);
  setInterval(tick, 200);
  setTimeout(pollLoop, SLOW_POLL_MS);
}

if (startPage()) {
  await attempt(sessionId ? `Loading session ${sessionId}` : "Loading the studies", sessionId ? showSession : showChooser);
  pageReady();
}
