// The landing page: links to every page, the studies with their results and sessions, and on a
// `neckstudy serve --demo` server how far the demo's seeding is (it runs for minutes).
import { $, api, attempt, badge, el, pageReady, poll, startPage, table, when } from "/static/js/api.js";

const DEMO_POLL_MS = 5000;

function demoStudy(s) {
  const state = s.state === "failed" ? [" ", badge("failed"), ` ${s.error ?? ""}`] : s.state === "done" ? [" ", badge("done", "ok")] : [];
  return el(
    "p",
    { class: "demo-study" },
    el("a", { href: `/results?study=${s.study_id}` }, s.name),
    " ",
    el("progress", { max: Math.max(s.total, 1), value: s.done, "aria-label": `${s.name} participants done` }),
    ` ${s.done} of ${s.total} participants`,
    ...state,
  );
}

/** Show the demo's progress; false once there is nothing more to follow. */
async function showDemo() {
  const demo = await api("/demo");
  if (!demo.enabled) return false;
  $("#demo").hidden = false;
  const line = demo.running
    ? "Simulated participants run through the live runtime; each study's results fill in as its sessions end."
    : "The demo studies are seeded: open their results.";
  $("#demo-progress").replaceChildren(el("p", { class: "muted" }, line), ...demo.studies.map(demoStudy));
  return demo.running;
}

if (startPage()) {
  await attempt("Loading the studies", async () => {
    const [studies, participants] = await Promise.all([api("/studies"), api("/participants")]);
    $("#count-studies").textContent = `${studies.length} ${studies.length === 1 ? "study" : "studies"}`;
    $("#count-participants").textContent = `${participants.length} registered`;
    $("#studies").replaceChildren(
      studies.length
        ? table(
            ["Study", "Layer", "Protocol", "Created", ""],
            studies.map((s) => [
              el("a", { href: `/studies?id=${s.id}` }, s.title || s.name),
              s.layer,
              s.protocol_name,
              when(s.created_at),
              el("a", { href: `/results?study=${s.id}` }, "Results"),
            ]),
          )
        : el("p", {}, "No study yet: ", el("a", { href: "/studies" }, "create one"), "."),
    );
  });
  pageReady();
  let stopDemo = null;
  stopDemo = poll(
    async () => {
      if (!(await showDemo())) stopDemo?.();
    },
    DEMO_POLL_MS,
    "Reading the demo's progress",
  );
}
