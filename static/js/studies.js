// Studies: the list, creating one from a bundled protocol (or YAML), a study's protocol snapshot and sessions.
import { $, api, attempt, badge, el, idempotencyKey, notify, pageReady, query, startPage, table, when } from "/static/js/api.js";
import { rememberParticipantToken, stepText } from "/static/js/session.js";

const CUSTOM = "__yaml__";
let protocols = [];

async function showList(selected) {
  const studies = await api("/studies");
  $("#study-list").replaceChildren(
    studies.length
      ? table(
          ["Study", "Layer", "Protocol", "Created"],
          studies.map((s) => [el("a", { href: `/studies?id=${s.id}`, "data-study": s.name }, s.title || s.name), s.layer, s.protocol_name, when(s.created_at)]),
        )
      : el("p", { class: "muted" }, "No study yet."),
  );
  for (const row of $("#study-list").querySelectorAll("tbody tr")) {
    row.classList.toggle("selected", row.querySelector(`a[href="/studies?id=${selected}"]`) !== null);
  }
}

function describeProtocol() {
  const name = $("#study-protocol").value;
  $("#yaml-box").hidden = name !== CUSTOM;
  const p = protocols.find((x) => x.name === name);
  $("#protocol-summary").textContent = p
    ? `${p.layer} layer · controllers: ${p.controllers.join(", ")} · tasks: ${p.tasks.join(", ")} · hash ${p.hash.slice(0, 12)}`
    : "A protocol of your own, checked by the server before the study is created.";
}

function snapshotView(snap) {
  const tasks = table(
    ["Task", "Familiarization (s)", "Trial (s)", "Trials per presentation", "Controlled in familiarization"],
    snap.tasks.map((t) => [t.name, t.familiarization_s, t.trial_s, t.trials_per_controller_presentation, t.control_during_familiarization ? "yes" : "no"]),
    { numeric: [1, 2, 3] },
  );
  const facts = [
    ["Protocol", `${snap.name} v${snap.version}: ${snap.title}`],
    ["Layer", snap.layer],
    ["Controllers", snap.controllers.join(", ")],
    ["Comparison", `${snap.comparison.scheme}; no preference ${snap.comparison.allow_no_preference ? "allowed" : "not allowed"}; ties: ${snap.comparison.tie_policy}`],
    ["Scoring", `${snap.scoring.source}; normalization ${snap.scoring.normalization}; repeats ${snap.scoring.average_repeats ? "averaged" : "kept"}`],
    ["Blinding", `labels ${snap.blinding.labels.join(" / ")}; experimenter ${snap.blinding.experimenter_blinded ? "blinded" : "not blinded"}`],
    ["Seed", String(snap.randomization.seed)],
  ];
  return [table(["", ""], facts), tasks];
}

async function showStudy(id) {
  const [study, sessions, participants] = await Promise.all([api(`/studies/${id}`), api(`/studies/${id}/sessions`), api("/participants")]);
  $("#study-detail").hidden = false;
  $("#detail-title").textContent = `${study.title || study.name} (${study.layer}, study ${study.id})`;
  $("#detail-results").href = `/results?study=${study.id}`;
  $("#snapshot").replaceChildren(...snapshotView(study.protocol_snapshot), el("p", { class: "muted small" }, `hash ${study.protocol_hash}`));
  $("#snapshot-json").textContent = JSON.stringify(study.protocol_snapshot, null, 2);
  $("#sessions").replaceChildren(
    sessions.length
      ? table(
          ["Session", "Participant", "Status", "Next", ""],
          sessions.map((s) => [String(s.id), s.participant, badge(s.status), stepText(s.next), el("a", { href: `/runner?session=${s.id}` }, "Open runner")]),
        )
      : el("p", { class: "muted" }, "No session yet."),
  );
  $("#session-participant").replaceChildren(
    el("option", { value: "" }, participants.length ? "Choose a participant…" : "No participant registered"),
    ...participants.map((p) => el("option", { value: p.code }, p.code)),
  );
}

if (startPage()) {
  const selected = query("id");
  await attempt("Loading the protocols", async () => {
    protocols = await api("/protocols");
    $("#study-protocol").replaceChildren(
      ...protocols.map((p) => el("option", { value: p.name }, `${p.title} (${p.name})`)),
      el("option", { value: CUSTOM }, "A protocol of my own (YAML)…"),
    );
    describeProtocol();
  });
  $("#study-protocol").addEventListener("change", describeProtocol);
  $("#validate-yaml").addEventListener("click", () =>
    attempt("Validating the protocol", async () => {
      const p = await api("/protocols/validate", { method: "POST", body: { yaml: $("#study-yaml").value } });
      notify(`Valid: ${p.name} (${p.layer}), controllers ${p.controllers.join(", ")}, tasks ${p.tasks.join(", ")}`, "ok");
    }),
  );
  $("#create-study").addEventListener("submit", (event) => {
    event.preventDefault();
    attempt("Creating the study", async () => {
      const name = $("#study-protocol").value;
      const body = { name: $("#study-name").value.trim() };
      if ($("#study-title").value.trim()) body.title = $("#study-title").value.trim();
      if (name === CUSTOM) body.protocol_yaml = $("#study-yaml").value;
      else body.protocol = name;
      const study = await api("/studies", { method: "POST", body, key: idempotencyKey("study") });
      notify(`Study ${study.name} created`, "ok");
      history.replaceState(null, "", `/studies?id=${study.id}`);
      await Promise.all([showList(study.id), showStudy(study.id)]);
    });
  });
  $("#start-session").addEventListener("submit", (event) => {
    event.preventDefault();
    attempt("Starting the session", async () => {
      const studyId = query("id");
      const participant = $("#session-participant").value;
      if (!participant) throw new Error("choose a participant first");
      const session = await api(`/studies/${studyId}/sessions`, { method: "POST", body: { participant }, key: idempotencyKey("session") });
      rememberParticipantToken(session.id, session.participant_token);
      location.assign(`/runner?session=${session.id}`);
    });
  });
  await attempt("Loading the studies", () => showList(selected));
  if (selected) await attempt(`Loading study ${selected}`, () => showStudy(selected));
  pageReady();
}
