// The dashboard: the list of sessions (/ui) and one session live (/ui/sessions/ID).
// Everything it shows comes from the daemon's API with the tab's token; text from the API is
// only ever set as textContent, never parsed as HTML.

import { ApiError, authHeaders, get, sessionPath, tokens } from "./api.mjs";
import * as fmt from "./format.mjs";
import { SeriesPlot } from "./plots.mjs";
import { EventFeed } from "./sse.mjs";

const kListPollMs = 2000;
const kFollowPollMs = 500;
const kActionRows = 10;
const kActionsRefreshMs = 500;

const $ = (id) => document.getElementById(id);

// An element with text and attributes; children appended.
function el(tag, { text, className, attrs } = {}, children = []) {
  const e = document.createElement(tag);
  if (text !== undefined) e.textContent = text;
  if (className) e.className = className;
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  for (const c of children) e.append(c);
  return e;
}

function show(view) {
  for (const id of ["token-view", "list-view", "session-view"]) $(id).hidden = id !== view;
}

function setStatus(text, state) {
  const s = $("connection");
  s.textContent = text;
  s.dataset.state = state;
}

function showError(message) {
  const e = $("error");
  e.textContent = message;
  e.hidden = !message;
}

// ---- the token -----------------------------------------------------------------------------

let afterToken = null;

function askForToken(refused) {
  show("token-view");
  setStatus("token needed", "token");
  $("token-error").textContent = refused
    ? "The daemon refused this token (401). Check it and try again."
    : "";
  $("token-error").hidden = !refused;
  $("token").focus();
}

function setUpTokenForm() {
  $("token-form").addEventListener("submit", (e) => {
    e.preventDefault();
    const value = $("token").value.trim();
    if (!value) return;
    tokens.set(value);
    $("token").value = "";
    $("forget-token").hidden = false;
    const next = afterToken;
    afterToken = null;
    if (next) next();
  });
  $("forget-token").hidden = !tokens.get();
  $("forget-token").addEventListener("click", () => {
    tokens.clear();
    location.reload();
  });
}

// Runs `view`; a 401 anywhere in it asks for a token and runs it again after.
async function guarded(view) {
  try {
    showError("");
    await view();
  } catch (e) {
    if (e instanceof ApiError && e.status === 401) {
      afterToken = () => guarded(view);
      askForToken(Boolean(tokens.get()));
      return;
    }
    setStatus("error", "error");
    showError(e instanceof ApiError ? `${e.message} (${e.status} ${e.code})` : String(e));
  }
}

// ---- the list ------------------------------------------------------------------------------

function kindOf(s) {
  return s.agent && s.agent !== "mbrl" ? s.agent : s.kind;
}

function renderSessions(sessions) {
  const body = $("sessions").tBodies[0];
  const rows = sessions.map((s) => {
    const link = el("a", { text: s.name || s.id, attrs: { href: `/ui/sessions/${encodeURIComponent(s.id)}` } });
    const latency = s.act_latency || {};
    const act = el("td", { text: fmt.formatSeconds(latency.recent_mean), className: "num" });
    if (latency.count) {
      act.title = `last ${fmt.formatSeconds(latency.last)}, max ${fmt.formatSeconds(latency.recent_max)} of the latest acts; ${latency.count} in all`;
    }
    return el("tr", { attrs: { "data-id": s.id } }, [
      el("td", {}, [link]),
      el("td", { text: s.id, className: "id" }),
      el("td", { text: kindOf(s) }),
      el("td", { text: String(s.buffer_size), className: "num" }),
      el("td", { text: String(s.model_version), className: "num" }),
      el("td", { text: fmt.formatAgo(s.last_refit_at), attrs: { title: s.last_refit_at || "" } }),
      act,
    ]);
  });
  body.replaceChildren(...rows);
  $("no-sessions").hidden = sessions.length > 0;
}

async function listView() {
  show("list-view");
  document.title = "sindyrld: sessions";
  const follow = $("follow");
  follow.checked = sessionStorage.getItem("sindyrld.follow") === "1";
  follow.addEventListener("change", () => {
    sessionStorage.setItem("sindyrld.follow", follow.checked ? "1" : "0");
  });
  let known = null;
  // The first answer's errors (a 401 among them) go to guarded(); later ones only show.
  const refresh = async () => {
    const { sessions } = await get("/v1/sessions");
    renderSessions(sessions);
    setStatus("polling", "live");
    const ids = new Set(sessions.map((s) => s.id));
    if (known && follow.checked) {
      const fresh = sessions.filter((s) => !known.has(s.id));
      if (fresh.length) {
        location.assign(`/ui/sessions/${encodeURIComponent(fresh[fresh.length - 1].id)}`);
        return false;
      }
    }
    known = ids;
    return true;
  };
  if (!(await refresh())) return;
  const loop = async () => {
    try {
      showError("");
      if (!(await refresh())) return;
    } catch (e) {
      if (e instanceof ApiError && e.status === 401) {
        afterToken = () => guarded(listView);
        askForToken(true);
        return;
      }
      setStatus("offline", "error");
      showError(e.message);
    }
    setTimeout(loop, follow.checked ? kFollowPollMs : kListPollMs);
  };
  setTimeout(loop, follow.checked ? kFollowPollMs : kListPollMs);
}

// ---- one session ---------------------------------------------------------------------------

class SessionPage {
  constructor(id) {
    this.id = id;
    this.models = new Map(); // version -> model, as seen (kept beyond the daemon's history)
    this.current = null; // GET .../model
    this.bufferSize = 0;
    this.totalPushed = 0;
    this.refitAt = null;
    this.modelWork = Promise.resolve();
    this.modelWanted = 0; // highest version announced by a refit event
    this.actionsTimer = null;
    this.policy = null; // dyna: GET .../policy
    this.policyWork = Promise.resolve();
    this.policyWanted = 0; // highest version announced by a policy event
    this.policyPlot = new SeriesPlot($("policy-plot"), {
      xLabel: "policy version",
      yLabel: "surrogate return",
    });
    this.coefPlot = new SeriesPlot($("coef-plot"), {
      xLabel: "transitions stored at the fit",
      yLabel: "coefficient",
    });
    this.rmsePlot = new SeriesPlot($("rmse-plot"), {
      xLabel: "transitions stored at the fit",
      yLabel: "rmse of the derivative",
    });
  }

  async load() {
    show("session-view");
    this.session = await get(sessionPath(this.id));
    const s = this.session;
    document.title = `sindyrld: ${s.name || s.id}`;
    $("session-title").textContent = s.name || s.id;
    const agent = s.agent && s.agent.kind && s.agent.kind !== "mbrl" ? s.agent.kind : null;
    // dyna learns a model as mbrl does, and a policy in it.
    this.isDyna = agent === "dyna";
    this.hasModel = !agent || this.isDyna;
    $("session-meta").textContent =
      `${s.id} · ${agent || s.model.kind} · states ${s.state_names.join(", ")} · ` +
      `actions ${s.action_names.join(", ")} · dt ${s.dt}`;
    this.bufferSize = s.buffer_size;
    if (this.hasModel) {
      const history = await get(sessionPath(this.id, "/model/history"));
      fmt.mergeModels(this.models, history.models);
    }
    await this.fetchCurrent();
    this.renderModel();
    if (this.isDyna) await this.fetchPolicy();
    this.renderPolicy();
    this.renderCounts();
    await this.refreshActions();
    this.feed = new EventFeed(sessionPath(this.id, "/events"), {
      headers: authHeaders,
      onEvent: (e) => this.onEvent(e),
      onState: (state) => this.onFeedState(state),
      onFailure: (status, body) => this.onFeedFailure(status, body),
    }).start();
  }

  async fetchCurrent() {
    try {
      this.current = await get(sessionPath(this.id, "/model"));
      if (this.hasModel) fmt.mergeModels(this.models, [this.current]);
    } catch (e) {
      if (!(e instanceof ApiError && e.code === "not_ready")) throw e;
      this.current = null;
    }
  }

  async fetchPolicy() {
    try {
      this.policy = await get(sessionPath(this.id, "/policy"));
    } catch (e) {
      if (!(e instanceof ApiError && e.code === "not_ready")) throw e;
      this.policy = null;
    }
  }

  onFeedState(state) {
    if (state === "live") setStatus("live", "live");
    if (state === "reconnecting") setStatus("reconnecting", "warn");
    if (state === "ended") setStatus("ended", "ended");
  }

  onFeedFailure(status, body) {
    const message = body && body.error ? body.error.message : `answer ${status}`;
    if (status === 401) {
      afterToken = () => this.feed.start();
      askForToken(true);
      return;
    }
    if (status === 404) {
      this.ended("This session no longer exists; what it showed last stays on the page.");
      return;
    }
    setStatus("events refused", "error");
    showError(`The event stream was refused: ${message} (${status}). Trying again in 10 s.`);
    if (status === 429) setTimeout(() => this.feed.start(), 10000);
  }

  ended(message) {
    setStatus("ended", "ended");
    const n = $("session-ended");
    n.textContent = message;
    n.hidden = false;
  }

  onEvent(e) {
    let data = null;
    try {
      data = JSON.parse(e.data);
    } catch (err) {
      return;
    }
    if (e.type === "transitions") {
      this.bufferSize = data.buffer_size;
      this.totalPushed = data.total_pushed;
      this.renderCounts();
      this.scheduleActions();
    } else if (e.type === "refit") {
      if (data.refit_at) this.refitAt = data.refit_at;
      this.modelWanted = Math.max(this.modelWanted, data.model_version);
      this.renderCounts();
      this.queueModel();
    } else if (e.type === "policy") {
      this.policyWanted = Math.max(this.policyWanted, data.policy_version);
      this.queuePolicy();
    } else if (e.type === "end") {
      this.ended("This session was deleted; what it showed last stays on the page.");
    }
  }

  // Fetches the announced model, one fetch at a time; the history too when versions were
  // skipped (events coalesce, so a reader may hear of version 9 after 7).
  queueModel() {
    this.modelWork = this.modelWork.then(async () => {
      const wanted = this.modelWanted;
      const have = this.current && Number.isInteger(this.current.version) ? this.current.version : 0;
      if (wanted <= have) return;
      try {
        if (wanted > have + 1 && this.models.size > 0) {
          const history = await get(sessionPath(this.id, "/model/history"));
          fmt.mergeModels(this.models, history.models);
        }
        await this.fetchCurrent();
        this.renderModel();
      } catch (e) {
        showError(e.message);
      }
    });
  }

  // Fetches the announced policy, one fetch at a time (its history holds the ones skipped).
  queuePolicy() {
    this.policyWork = this.policyWork.then(async () => {
      const have = this.policy ? this.policy.policy_version : 0;
      if (this.policyWanted <= have) return;
      try {
        await this.fetchPolicy();
        this.renderPolicy();
      } catch (e) {
        showError(e.message);
      }
    });
  }

  scheduleActions() {
    if (this.actionsTimer) return;
    this.actionsTimer = setTimeout(async () => {
      this.actionsTimer = null;
      try {
        await this.refreshActions();
      } catch (e) {
        if (!(e instanceof ApiError && e.status === 404)) showError(e.message);
      }
    }, kActionsRefreshMs);
  }

  renderCounts() {
    const version = this.current && Number.isInteger(this.current.version) ? this.current.version : 0;
    const parts = [`buffer ${this.bufferSize}`];
    if (this.totalPushed > this.bufferSize) parts.push(`${this.totalPushed} stored in all`);
    if (this.hasModel) parts.push(`model v${version}`);
    if (this.refitAt) parts.push(`last refit ${fmt.formatAgo(this.refitAt)}`);
    $("session-counts").textContent = parts.join(" · ");
  }

  renderModel() {
    const m = this.current;
    const eqs = $("equations");
    eqs.dataset.version = String(m && Number.isInteger(m.version) ? m.version : 0);
    if (!m) {
      eqs.replaceChildren(el("p", { text: "No model yet: the session has not been fitted.", className: "note" }));
    } else if (!Array.isArray(m.equations)) {
      eqs.replaceChildren(el("p", { text: m.note || "This model has no equations.", className: "note" }));
    } else {
      eqs.replaceChildren(...m.equations.map((line, i) => el("code", { text: line, className: "equation", attrs: { "data-state": String(i) } })));
    }
    this.renderCoefficients(m);
    const fit = m && m.fit ? m.fit : null;
    const facts = [];
    if (m && Number.isInteger(m.version)) facts.push(`version ${m.version}`);
    if (fit && Number.isFinite(fit.samples)) facts.push(`${fit.samples} samples`);
    if (fit && Number.isFinite(fit.at_transition)) facts.push(`at transition ${fit.at_transition}`);
    if (fit && Number.isFinite(fit.nonzero)) facts.push(`${fit.nonzero} nonzero`);
    if (fit && Array.isArray(fit.rmse)) facts.push(`rmse ${fit.rmse.map((r) => fmt.formatNumber(r)).join(", ")}`);
    if (m && m.ensemble) facts.push(`ensemble of ${m.ensemble.n_models} (${m.ensemble.aggregate})`);
    $("model-facts").textContent = facts.join(" · ");
    const models = fmt.sortedModels(this.models);
    if (this.hasModel) {
      this.coefPlot.update(fmt.coefficientSeries(models));
      this.rmsePlot.update(fmt.rmseSeries(models));
    }
    $("plots").hidden = !this.hasModel;
    this.renderCounts();
    $("history-note").textContent = models.length
      ? `${models.length} models, versions ${models[0].version} to ${models[models.length - 1].version}`
      : "no models yet";
  }

  renderPolicy() {
    $("policy").hidden = !this.isDyna;
    if (!this.isDyna) return;
    const p = this.policy;
    const eqs = $("policy-equations");
    eqs.dataset.version = String(p ? p.policy_version : 0);
    $("policy-facts").textContent = p ? fmt.policyFacts(p) : "No policy yet: it is trained after the first model.";
    this.policyPlot.update(fmt.policyReturnSeries(p));
    const sparse = p && p.sparse && Array.isArray(p.sparse.equations) ? p.sparse : null;
    if (!p) {
      eqs.replaceChildren();
    } else if (!sparse) {
      eqs.replaceChildren(el("p", { text: "No sparse policy: its fit failed after this training.", className: "note" }));
    } else {
      eqs.replaceChildren(...sparse.equations.map((line, i) => el("code", { text: line, className: "equation", attrs: { "data-action": String(i) } })));
    }
    const facts = [];
    if (sparse && Number.isFinite(sparse.nonzero)) facts.push(`${sparse.nonzero} nonzero`);
    if (sparse && sparse.surrogate_return !== undefined) facts.push(`surrogate return ${fmt.formatNumber(sparse.surrogate_return)}`);
    $("policy-sparse-facts").textContent = facts.join(" · ");
  }

  renderCoefficients(m) {
    const table = $("coefficients");
    const rows = fmt.coefficientRows(m);
    const ensemble = Boolean(m && m.ensemble);
    table.hidden = rows.length === 0;
    table.classList.toggle("ensemble", ensemble);
    const head = ["term", "coefficient"];
    if (ensemble) head.push("± std (members)", "inclusion");
    table.tHead.replaceChildren(el("tr", {}, head.map((h) => el("th", { text: h }))));
    table.tBodies[0].replaceChildren(
      ...rows.map((r) => {
        const cells = [
          el("td", { text: fmt.termLabel(r.state, r.feature) }),
          el("td", { text: fmt.formatNumber(r.value), className: "num" }),
        ];
        if (ensemble) {
          cells.push(el("td", { text: r.std === null ? fmt.kNone : `± ${fmt.formatNumber(r.std)}`, className: "num std" }));
          cells.push(el("td", { text: r.inclusion === null ? fmt.kNone : r.inclusion.toFixed(2), className: "num" }));
        }
        return el("tr", {}, cells);
      }),
    );
  }

  async refreshActions() {
    const start = Math.max(0, this.bufferSize - kActionRows);
    const page = await get(sessionPath(this.id, `/transitions?start=${start}&limit=${kActionRows}`));
    const s = this.session;
    const table = $("actions");
    const head = ["t", ...s.action_names.map((n) => n), ...s.state_names.map((n) => `${n} (before)`)];
    table.tHead.replaceChildren(el("tr", {}, head.map((h) => el("th", { text: h }))));
    const rows = [...page.transitions].reverse().map((t) =>
      el("tr", {}, [
        el("td", { text: fmt.formatNumber(t.t), className: "num" }),
        ...t.u.map((u) => el("td", { text: fmt.formatNumber(u), className: "num action" })),
        ...t.x.map((x) => el("td", { text: fmt.formatNumber(x), className: "num" })),
      ]),
    );
    table.tBodies[0].replaceChildren(...rows);
    $("no-actions").hidden = rows.length > 0;
  }
}

async function sessionView(id) {
  await new SessionPage(id).load();
}

function main() {
  setUpTokenForm();
  const r = fmt.route(location.pathname);
  if (r.view === "session") {
    guarded(() => sessionView(r.id));
  } else {
    guarded(listView);
  }
}

main();
