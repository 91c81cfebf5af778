// Results of one study: the summary tables, every analysis the server lists (figure, data, downloads)
// and the exports; refreshed every few seconds while the study runs.
import { $, ApiError, api, attempt, badge, blobUrl, currentUser, download, el, notify, pageReady, poll, query, startPage, table } from "/static/js/api.js";
import { stepText, taskName } from "/static/js/session.js";

const REFRESH_MS = 5000; // the tables
// Figures are drawn by the server (matplotlib): while a session runs live on the same machine, they
// are redrawn at most this often, whatever the tables do.
const FIGURES_MS = 15000;
const EXPORTS = ["trials", "comparisons", "points", "normalized_scores", "summary"];
const fmt = (x, digits = 3) => (typeof x === "number" ? String(+x.toFixed(digits)) : String(x ?? ""));

let studyId = null;
let studyName = "";
let shownData = null; // what the figures were drawn from: redrawn only when it changes
let drawnAt = -Infinity;

function exportButtons(isAdmin) {
  const kinds = isAdmin ? [...EXPORTS, "participants"] : EXPORTS;
  return kinds.flatMap((kind) =>
    ["csv", "json"].map((format) =>
      el(
        "button",
        {
          type: "button",
          "data-export": `${kind}.${format}`,
          onclick: () =>
            attempt(`Downloading ${kind} (${format})`, async () => {
              const name = await download(`/studies/${studyId}/export/${kind}?format=${format}`, `${studyName}_${kind}.${format}`);
              notify(`Downloaded ${name}`, "ok");
            }),
        },
        `${kind.replaceAll("_", " ")} · ${format.toUpperCase()}`,
      ),
    ),
  );
}

function summaryTables(summary, tasks) {
  const perTask = summary.points_per_task;
  const controllers = [...new Set(Object.values(perTask).flatMap((per) => Object.keys(per)))].sort();
  $("#points").replaceChildren(
    controllers.length
      ? table(
          ["Controller", ...tasks.map(taskName), "Total"],
          controllers.map((c) => {
            const cells = tasks.map((t) => perTask[t]?.[c] ?? 0);
            return [c, ...cells.map((v) => fmt(v)), fmt(cells.reduce((a, b) => a + b, 0))];
          }),
          { numeric: tasks.map((_, i) => i + 1).concat(tasks.length + 1) },
        )
      : el("p", { class: "muted" }, "No task finished yet."),
  );
  const prefs = Object.entries(summary.preference_counts);
  $("#preferences").replaceChildren(
    prefs.length
      ? table(
          ["Controller", "Shown", "Preferred", "Not preferred", "No preference"],
          prefs.map(([c, n]) => [c, String(n.shown), String(n.preferred), String(n.not_preferred), String(n.no_preference)]),
          { numeric: [1, 2, 3, 4] },
        )
      : el("p", { class: "muted" }, "No answer yet."),
  );
  const norm = Object.entries(summary.normalized_scores);
  $("#normalized").replaceChildren(
    norm.length
      ? table(["Controller", "n", "Mean", "SD (population)"], norm.map(([c, s]) => [c, String(s.n), fmt(s.mean), fmt(s.sd)]), { numeric: [1, 2, 3] })
      : el("p", { class: "muted" }, "No normalized score yet (they appear when a participant's task is finished)."),
  );
}

const strip = (url) => url.replace(/^\/api\/v1/, "");
const FORMAT_ORDER = ["png", "svg", "csv", "json"];
const articles = new Map(); // analysis name -> its <article>, kept across refreshes

/** The card of one analysis: title, body (figure or why not yet) and a download per format. */
function card(a) {
  let node = articles.get(a.name);
  if (!node) {
    node = el("article", { class: "panel figure", "data-analysis": a.name }, el("h3", {}), el("div", { class: "body" }), el("div", { class: "row downloads" }));
    articles.set(a.name, node);
  }
  node.dataset.available = String(a.available);
  $("h3", node).textContent = a.title;
  $(".downloads", node).replaceChildren(
    "Download:",
    ...FORMAT_ORDER.filter((f) => a.urls[f]).map((f) =>
      el(
        "button",
        {
          type: "button",
          "data-download": `${a.name}.${f}`,
          disabled: !a.available,
          onclick: () => attempt(`Downloading ${a.name}.${f}`, () => download(strip(a.urls[f]), `${studyName}_${a.name}.${f}`)),
        },
        f.toUpperCase(),
      ),
    ),
  );
  return node;
}

/** Draw one analysis' figure; the previous image stays until the new one has arrived. */
async function drawFigure(a, node) {
  const body = $(".body", node);
  if (!a.available) {
    body.replaceChildren(el("p", { class: "notice" }, `Not available yet: ${a.reason}`));
    return;
  }
  try {
    const url = await blobUrl(strip(a.urls.png ?? a.urls.svg));
    const old = $("img", body);
    body.replaceChildren(el("img", { src: url, alt: a.title, "data-figure": a.name }));
    if (old) URL.revokeObjectURL(old.src);
  } catch (error) {
    body.replaceChildren(el("p", { class: "notice bad" }, `The figure failed to load (${error.status}): ${error.reason ?? error.message}`));
  }
}

/** Every analysis of the index, in its order; the server renders them one after the other. */
async function drawFigures(list) {
  const nodes = list.map(card);
  for (const [name, node] of articles) {
    if (!list.some((a) => a.name === name)) {
      node.remove();
      articles.delete(name);
    }
  }
  $("#figures").replaceChildren(...nodes);
  $("#analysis-note").textContent = "The server lists no analysis for this study.";
  $("#analysis-note").hidden = list.length > 0;
  for (const [i, a] of list.entries()) await drawFigure(a, nodes[i]);
}

async function loadAnalyses() {
  const exo = $("#exo-study").value;
  try {
    return (await api(`/studies/${studyId}/analysis${exo ? `?exo_study=${exo}` : ""}`)).analyses;
  } catch (error) {
    if (error instanceof ApiError && error.missingEndpoint) {
      $("#analysis-note").textContent = "This server does not serve the analysis figures yet; the tables above come from the study's exports.";
      $("#analysis-note").hidden = false;
      return null;
    }
    throw error;
  }
}

async function refresh(study, onTables) {
  const [summary, sessions, list] = await Promise.all([api(`/studies/${studyId}/export/summary`), api(`/studies/${studyId}/sessions`), loadAnalyses()]);
  const tasks = study.protocol_snapshot.tasks.map((t) => t.name);
  const counts = sessions.reduce((n, s) => ({ ...n, [s.status]: (n[s.status] ?? 0) + 1 }), {});
  $("#session-counts").replaceChildren(...Object.entries(counts).map(([k, v]) => badge(`${v} ${k}`, k)));
  $("#sessions").replaceChildren(
    sessions.length
      ? table(["Session", "Participant", "Status", "Now", ""], sessions.map((s) => [String(s.id), s.participant, badge(s.status), stepText(s.next), s.status === "active" ? el("a", { href: `/runner?session=${s.id}` }, "Runner") : ""]))
      : el("p", { class: "muted" }, "No session yet."),
  );
  summaryTables(summary, tasks);
  onTables?.();
  const data = JSON.stringify([summary, list]);
  if (list !== null && data !== shownData && performance.now() - drawnAt >= FIGURES_MS) {
    shownData = data;
    drawnAt = performance.now();
    await drawFigures(list);
  }
  $("#updated").textContent = `updated ${new Date().toLocaleTimeString()}`;
  document.body.dataset.refreshed = String(Number(document.body.dataset.refreshed ?? 0) + 1);
}

if (startPage()) {
  await attempt("Loading the studies", async () => {
    const studies = await api("/studies");
    if (!studies.length) {
      $("#no-study").hidden = false;
      return;
    }
    studyId = Number(query("study")) || studies.at(-1).id;
    $("#study").replaceChildren(...studies.map((s) => el("option", { value: s.id, selected: s.id === studyId }, `${s.title || s.name} (${s.layer})`)));
    $("#study").addEventListener("change", () => location.assign(`/results?study=${$("#study").value}`));
    const study = await api(`/studies/${studyId}`);
    // A VR study's agreement with an exo study of the same participants needs that exo study.
    const exoStudies = studies.filter((s) => s.layer === "exo");
    $("#pair").hidden = study.layer !== "vr" || exoStudies.length === 0;
    const paired = Number(query("exo_study")) || null;
    $("#exo-study").replaceChildren(el("option", { value: "" }, "none"), ...exoStudies.map((s) => el("option", { value: s.id, selected: s.id === paired }, s.title || s.name)));
    $("#exo-study").addEventListener("change", () => location.assign(`/results?study=${studyId}${$("#exo-study").value ? `&exo_study=${$("#exo-study").value}` : ""}`));
    studyName = study.name;
    $("#exports").replaceChildren(...exportButtons(Boolean(currentUser()?.is_admin)));
    $("#results").hidden = false;
    await refresh(study, pageReady);
    setTimeout(() => poll(() => refresh(study), REFRESH_MS, "Refreshing the results"), REFRESH_MS);
  });
  pageReady();
}
