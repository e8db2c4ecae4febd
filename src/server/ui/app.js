// The dashboard: the session list, and one session's road, belief, model
// posterior, entropy and plans, updated from its event stream.

import { apiKey, setApiKey, getJson, explain, ApiError } from "./api.js";
import { openStream } from "./sse.js";
import { Layout, quantile } from "./belief.js";
import { heatmap, joint, lines, plans } from "./charts.js";
import { road } from "./road.js";
import { fmt } from "./svg.js";

// Steps kept for the charts; older ones scroll out, so a long session does not
// grow the tab's memory.
const MAX_COLUMNS = 600;
const MAX_PLANS = 600;
const LIST_EVERY_MS = 5000;
// While the open session's observations stream in, its count in the list is
// refreshed at most this often (the listing is the server's count, lagged or not).
const LIST_AFTER_EVENT_MS = 1000;
const POLL_EVERY_MS = 1000;

const $ = (id) => document.getElementById(id);
let current = null;

// The one message line; `source` lets the list's refresh clear only its own.
let messageSource = null;
function message(text, source = "session") {
  const box = $("message");
  box.textContent = text;
  box.hidden = !text;
  messageSource = text ? source : null;
}

// ---- the session list ----

let listTimer = null;
let listSoon = null;

// A listing within LIST_AFTER_EVENT_MS, however many events ask for one.
function refreshListSoon() {
  if (listSoon) return;
  listSoon = setTimeout(() => {
    listSoon = null;
    refreshList();
  }, LIST_AFTER_EVENT_MS);
}

async function refreshList() {
  clearTimeout(listTimer);
  try {
    const page = await getJson("/v1/sessions?limit=50");
    renderList(page.sessions ?? []);
    $("list-note").textContent = page.sessions?.length ? "" : "No live sessions.";
    if (messageSource === "list") message("");
  } catch (error) {
    if (error instanceof ApiError && (error.status === 404 || error.status === 405)) {
      $("list-note").textContent = "This server does not list sessions: open one by its id.";
      $("session-list").replaceChildren();
      return;
    }
    $("session-list").replaceChildren();
    $("list-note").textContent = "";
    message(explain(error), "list");
  }
  listTimer = setTimeout(refreshList, LIST_EVERY_MS);
}

function renderList(sessions) {
  const list = $("session-list");
  // Unchanged answers leave the list (and the focus in it) alone.
  const signature = JSON.stringify(sessions.map((s) => [s.id, s.steps])) + (current?.id ?? "");
  if (list.dataset.signature === signature) return;
  list.dataset.signature = signature;
  const focused = document.activeElement?.dataset?.id;
  const items = sessions.map((s) => {
    const li = document.createElement("li");
    const a = document.createElement("a");
    a.href = `#/sessions/${s.id}`;
    a.dataset.id = s.id;
    a.className = "session-link";
    if (current?.id === s.id) a.setAttribute("aria-current", "page");
    const id = document.createElement("code");
    id.textContent = s.id.slice(0, 8);
    id.title = s.id;
    const info = document.createElement("span");
    info.className = "info";
    const created = s.created ? new Date(s.created).toLocaleTimeString() : "";
    info.textContent = `${s.steps} steps${created ? ` · ${created}` : ""}`;
    a.append(id, " ", info);
    li.append(a);
    return li;
  });
  list.replaceChildren(...items);
  if (focused) list.querySelector(`[data-id="${CSS.escape(focused)}"]`)?.focus();
}

// ---- one session ----

class SessionView {
  constructor(id) {
    this.id = id;
    this.columns = [];
    this.steps = [];
    this.estimates = [];
    this.models = [];
    this.entropy = [];
    this.jsd = [];
    this.plans = [];
    this.state = null;
    this.plan = null;
    this.lastStep = null;
    this.stream = null;
    this.poll = null;
    this.pending = false;
    this.refused = false;
    this.seen = 0;
  }

  async open() {
    $("empty").hidden = true;
    $("view").hidden = false;
    $("session-title").textContent = `Session ${this.id}`;
    this.status("loading…");
    let view;
    try {
      view = await getJson(`/v1/sessions/${encodeURIComponent(this.id)}`);
    } catch (error) {
      this.refused = true;
      message(error.status === 404 ? `No session ${this.id} (404): it does not exist, was deleted or expired.` : explain(error));
      this.status("not available");
      return;
    }
    if (current !== this) return;
    message("");
    this.view = view;
    this.layout = new Layout(view);
    $("joint-panel").hidden = this.layout.parameters.length !== 2;
    this.add(view.last_step ?? 0, view.belief, view.estimate, view.entropy, null);
    this.lastStep = view.last_step;
    this.render();
    this.stream = openStream(`/v1/sessions/${encodeURIComponent(this.id)}/events`, {
      event: (e) => this.onEvent(e),
      status: (text) => this.status(text),
      refused: (error) => this.onRefused(error),
    });
  }

  close() {
    this.stream?.stop();
    clearTimeout(this.poll);
    this.poll = null;
  }

  status(text) {
    $("stream-status").textContent = `Stream: ${text}`;
  }

  onRefused(error) {
    const gone = String(error.problem?.type ?? "").endsWith("session-not-found");
    if (error.status === 404 && !gone) {
      // A server without the event stream: follow the session by polling it
      // (beliefs only; the road and the plans need the stream).
      this.status("this server has no event stream; polling the session every second (no road, no plans)");
      this.pollOnce();
      return;
    }
    this.status("stopped");
    message(error.status === 404 ? `The session ${this.id} is gone (404).` : explain(error));
  }

  async pollOnce() {
    if (current !== this) return;
    try {
      const view = await getJson(`/v1/sessions/${encodeURIComponent(this.id)}`);
      if (view.last_step !== this.lastStep) {
        this.lastStep = view.last_step;
        this.add(view.last_step, view.belief, view.estimate, view.entropy, null);
        this.schedule();
        refreshListSoon();
      }
    } catch (error) {
      message(explain(error));
      return;
    }
    this.poll = setTimeout(() => this.pollOnce(), POLL_EVERY_MS);
  }

  onEvent(e) {
    let data;
    try {
      data = JSON.parse(e.data);
    } catch {
      return;
    }
    this.seen += 1;
    switch (e.event) {
      case "observation":
        this.lastStep = data.step;
        this.state = data.state;
        this.add(data.step, data.belief, data.estimate, data.entropy, data.jsd_step);
        refreshListSoon();
        break;
      case "plan":
        this.plan = data;
        this.state = data.state ?? this.state;
        this.plans.push({ step: this.lastStep ?? 0, mode: data.mode, micros: data.stats?.micros ?? 0, action: data.action });
        if (this.plans.length > MAX_PLANS) this.plans.shift();
        break;
      case "lagged":
        this.status(`live; fell behind and skipped ${data.skipped} events`);
        break;
      case "end":
        this.status(`ended: the session was ${data.reason}`);
        message(`The session ${this.id} was ${data.reason}.`);
        break;
      default:
        return;
    }
    this.schedule();
  }

  add(step, belief, estimate, entropy, jsd) {
    this.steps.push(step);
    this.columns.push(Float64Array.from(belief));
    // The server's credible interval (docs/model.md §4.4); a server without one gets
    // the 5 % and 95 % quantiles of the marginal.
    const marginals = this.layout.axes.map((axis, k) => {
      const interval = estimate.intervals?.[axis.name];
      if (interval && Number.isFinite(interval.lower) && Number.isFinite(interval.upper)) {
        return { lo: interval.lower, hi: interval.upper };
      }
      const mass = this.layout.marginal(belief, k);
      return { lo: quantile(axis.values, mass, 0.05), hi: quantile(axis.values, mass, 0.95) };
    });
    this.estimates.push({ estimate, marginals });
    this.models.push(estimate.models ?? {});
    this.entropy.push(entropy);
    this.jsd.push(jsd);
    if (this.columns.length > MAX_COLUMNS) {
      for (const series of [this.steps, this.columns, this.estimates, this.models, this.entropy, this.jsd]) series.shift();
    }
  }

  // One redraw per frame however many events arrive in it.
  schedule() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      if (current === this) this.render();
    });
  }

  render() {
    const layout = this.layout;
    const last = this.estimates[this.estimates.length - 1]?.estimate;
    this.summary(last);

    const drawn = road($("road"), this.state, this.plan);
    $("road").dataset.state = this.state ? "observed" : "none";
    $("road-text").textContent = this.state
      ? this.state.vehicles
          .filter((v) => v.role !== "background")
          .map((v) => `${v.role} in lane ${v.lane} at ${fmt(v.x, 1)} m, ${fmt(v.v, 1)} m/s`)
          .join("; ") +
        `; ${this.state.vehicles.filter((v) => v.role === "background").length} background vehicles` +
        (drawn.hidden ? ` (${drawn.hidden} out of view)` : "") +
        (this.plan ? `; last plan: ${this.plan.mode}, ${this.plan.actions.length} stages` : "")
      : "No state observed yet: the road appears with the first observation.";

    heatmap($("heatmap"), layout, this.columns, this.steps);
    $("heatmap-text").textContent = `${layout.hypotheses.length} hypotheses × ${this.columns.length} steps (each column scaled to its largest mass).`;

    const holder = $("estimates");
    while (holder.children.length < layout.parameters.length) {
      const svg = document.createElementNS("http://www.w3.org/2000/svg", "svg");
      svg.setAttribute("role", "img");
      holder.append(svg);
    }
    layout.parameters.forEach((name, k) => {
      const svg = holder.children[k];
      svg.setAttribute("aria-label", `${name}: estimate over time`);
      lines(svg, {
        x: this.steps,
        series: [
          { name: "mean", values: this.estimates.map((e) => e.estimate.mean?.[name] ?? null) },
          { name: "MAP", values: this.estimates.map((e) => e.estimate.map?.[name] ?? null), cls: "s1 dashed" },
        ],
        band: { lo: this.estimates.map((e) => e.marginals[k].lo), hi: this.estimates.map((e) => e.marginals[k].hi) },
        yMin: layout.axes[k].values[0],
        yMax: layout.axes[k].values[layout.axes[k].values.length - 1],
        yLabel: name,
      });
    });

    if (layout.parameters.length === 2) {
      joint($("joint"), layout, this.columns[this.columns.length - 1]);
      $("joint-text").textContent = `${layout.parameters[0]} (up) × ${layout.parameters[1]} (across), now.`;
    }

    const names = layout.models;
    lines($("models"), {
      x: this.steps,
      series: names.map((m, k) => ({ name: m, values: this.models.map((p) => p[m] ?? null), cls: `s${k}` })),
      yMin: 0,
      yMax: 1,
      yLabel: "mass",
    });
    $("models-text").textContent = names
      .map((m) => `${m} ${fmt(this.models[this.models.length - 1]?.[m] ?? null, 3)}`)
      .join(", ");

    lines($("entropy"), {
      x: this.steps,
      series: [
        { name: "entropy", values: this.entropy },
        { name: "jsd_step", values: this.jsd, cls: "s2" },
      ],
      yMin: 0,
      yLabel: "nats",
    });
    $("entropy-text").textContent = `entropy ${fmt(this.entropy[this.entropy.length - 1], 3)} nats; jsd_step ${fmt(this.jsd[this.jsd.length - 1], 4)} nats.`;

    plans($("plans"), this.plans);
    const latest = this.plans[this.plans.length - 1];
    $("plans-text").textContent = latest
      ? `${this.plans.length} plans; latest ${latest.mode}, ${fmt(latest.micros / 1000, 1)} ms, action ${fmt(latest.action, 2)} m/s².`
      : "No plan yet.";
  }

  summary(estimate) {
    const rows = [
      ["step", this.lastStep ?? "–"],
      ["time", this.lastStep !== null && this.lastStep !== undefined ? `${fmt(this.lastStep * this.view.config.dt, 1)} s` : "–"],
      ["MAP", estimate ? Object.entries(estimate.map).map(([k, v]) => `${k} ${fmt(v)}`).join(", ") : "–"],
      ["model", estimate?.map_model ?? "–"],
      ["entropy", `${fmt(this.entropy[this.entropy.length - 1], 3)} nats`],
      ["plan", this.plan ? `${this.plan.mode}, a = ${fmt(this.plan.action)} m/s²` : "–"],
    ];
    if (this.view.expires_at) rows.push(["expires", new Date(this.view.expires_at).toLocaleTimeString()]);
    const dl = $("summary");
    dl.replaceChildren(
      ...rows.flatMap(([k, v]) => {
        const dt = document.createElement("dt");
        dt.textContent = k;
        const dd = document.createElement("dd");
        dd.textContent = String(v);
        return [dt, dd];
      }),
    );
  }
}

// ---- navigation ----

function route() {
  const match = /^#\/sessions\/([^/]+)$/.exec(location.hash);
  const id = match ? decodeURIComponent(match[1]) : null;
  if (current?.id === id) return;
  current?.close();
  current = null;
  document.querySelectorAll(".session-link").forEach((a) => {
    if (a.dataset.id === id) a.setAttribute("aria-current", "page");
    else a.removeAttribute("aria-current");
  });
  if (!id) {
    $("view").hidden = true;
    $("empty").hidden = false;
    return;
  }
  current = new SessionView(id);
  current.open();
}

function reopen() {
  const id = current?.id;
  current?.close();
  current = null;
  if (id) route();
}

function start() {
  const keyInput = $("key-input");
  const showKey = () => {
    keyInput.value = "";
    keyInput.placeholder = apiKey() ? "a key is set for this tab" : "none (open server)";
  };
  showKey();
  $("key-form").addEventListener("submit", (event) => {
    event.preventDefault();
    setApiKey(keyInput.value.trim());
    showKey();
    message("");
    refreshList();
    reopen();
  });
  $("key-forget").addEventListener("click", () => {
    setApiKey("");
    showKey();
    refreshList();
    reopen();
  });
  $("id-form").addEventListener("submit", (event) => {
    event.preventDefault();
    const id = $("id-input").value.trim();
    if (id) location.hash = `#/sessions/${encodeURIComponent(id)}`;
  });
  window.addEventListener("hashchange", route);
  refreshList();
  route();
}

start();
