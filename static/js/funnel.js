// The funnel: every controller's status (candidate, passed, rejected) per layer, with the reason.
import { $, api, badge, el, pageReady, poll, startPage, table } from "/static/js/api.js";

const LAYERS = ["sim", "vr", "exo"];
const LAYER_NAMES = { sim: "Simulation", vr: "VR", exo: "Exo (brace)" };

function cell(name, entry) {
  if (!entry) return el("span", { class: "muted", title: "no study of this layer has compared it yet" }, "—");
  return el(
    "div",
    { "data-status": entry.status },
    badge(entry.status),
    el("div", { class: "small" }, entry.reason ?? ""),
    entry.variant && entry.variant !== name ? el("div", { class: "small muted mono" }, entry.variant) : null,
  );
}

async function refresh() {
  const funnel = await api("/funnel");
  const layers = funnel.layers;
  const controllers = [...new Set(LAYERS.flatMap((l) => Object.keys(layers[l] ?? {})))].sort();
  $("#funnel").replaceChildren(
    table(
      ["Controller", ...LAYERS.map((l) => LAYER_NAMES[l])],
      controllers.map((c) => [el("strong", { "data-controller": c }, c), ...LAYERS.map((l) => cell(c, layers[l]?.[c]))]),
    ),
  );
  $("#source").textContent = funnel.screening_source ? `Screening result: ${funnel.screening_source}` : "No screening result yet (run neckstudy screen).";
  $("#updated").textContent = `updated ${new Date().toLocaleTimeString()}`;
  pageReady();
}

if (startPage()) poll(refresh, 10_000, "Loading the funnel");
