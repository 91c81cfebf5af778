// Participants: register with demographics and consent, list the pseudonymous codes.
import { $, api, attempt, el, idempotencyKey, pageReady, startPage, table, when } from "/static/js/api.js";

let participants = [];

function localNow() {
  const now = new Date();
  now.setMinutes(now.getMinutes() - now.getTimezoneOffset());
  return now.toISOString().slice(0, 16);
}

function showList() {
  const filter = $("#filter").value.trim().toUpperCase();
  const shown = participants.filter((p) => p.code.includes(filter));
  $("#participant-list").replaceChildren(
    shown.length
      ? table(["Code", "Registered", ""], shown.map((p) => [el("span", { class: "mono", "data-code": p.code }, p.code), when(p.created_at), el("a", { href: `/runner?participant=${p.code}` }, "Start a session")]))
      : el("p", { class: "muted" }, participants.length ? "No code matches." : "Nobody registered yet."),
  );
}

async function load() {
  participants = (await api("/participants")).reverse(); // newest first
  showList();
}

/** The request body: only what was filled in; consent needs its version and time together. */
function body() {
  const out = {};
  if ($("#age").value !== "") out.age = Number($("#age").value);
  if ($("#sex").value) out.sex = $("#sex").value;
  if ($("#vr-experience").value) out.vr_experience = $("#vr-experience").value;
  if ($("#glasses").value) out.glasses = $("#glasses").value === "true";
  if ($("#consent").checked) {
    out.consent_version = $("#consent-version").value.trim();
    const at = $("#consent-at").value;
    if (!at) throw new Error("give the time consent was given");
    out.consent_given_at = new Date(at).toISOString();
  }
  return out;
}

if (startPage()) {
  $("#consent-at").value = localNow();
  $("#filter").addEventListener("input", showList);
  $("#register").addEventListener("submit", (event) => {
    event.preventDefault();
    attempt("Registering the participant", async () => {
      const p = await api("/participants", { method: "POST", body: body(), key: idempotencyKey("participant") });
      $("#registered").replaceChildren("Registered: ", el("strong", { class: "mono", id: "new-code" }, p.code), " — ", el("a", { href: `/runner?participant=${p.code}` }, "start a session"));
      $("#registered").hidden = false;
      $("#register").reset();
      $("#consent-at").value = localNow();
      await load();
    });
  });
  await attempt("Loading the participants", load);
  pageReady();
}
