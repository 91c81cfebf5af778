// The landing page: links to every page, and the studies with their results and sessions.
import { $, api, attempt, el, pageReady, startPage, table, when } from "/static/js/api.js";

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
}
