// What the page shows, computed from the API's JSON: no DOM here (tested with node --test).

// "—" for what is not there.
export const kNone = "\u2014";

// A duration in seconds: "0.81 ms", "12.3 ms", "1.24 s".
export function formatSeconds(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return kNone;
  if (seconds < 0.01) return `${(seconds * 1000).toFixed(2)} ms`;
  if (seconds < 1) return `${(seconds * 1000).toFixed(1)} ms`;
  return `${seconds.toFixed(2)} s`;
}

// How long ago an ISO 8601 time was: "4 s ago", "3 min ago", "2 h ago".
export function formatAgo(iso, nowMs = Date.now()) {
  if (!iso) return kNone;
  const then = Date.parse(iso);
  if (Number.isNaN(then)) return kNone;
  const s = Math.max(0, (nowMs - then) / 1000);
  if (s < 60) return `${Math.floor(s)} s ago`;
  if (s < 3600) return `${Math.floor(s / 60)} min ago`;
  if (s < 86400) return `${Math.floor(s / 3600)} h ago`;
  return `${Math.floor(s / 86400)} d ago`;
}

// A coefficient for the table: four decimals, or exponent form for the very small or large.
export function formatNumber(x) {
  if (x === null || x === undefined || !Number.isFinite(x)) return kNone;
  const a = Math.abs(x);
  if (a !== 0 && (a < 1e-3 || a >= 1e5)) return x.toExponential(3);
  return x.toFixed(4);
}

// The label of coefficient Ξ[i][j]: the state's derivative and the feature, as in the
// equations: "(v)' p".
export function termLabel(stateName, feature) {
  return `(${stateName})' ${feature}`;
}

export function hasCoefficients(model) {
  return Boolean(model && Array.isArray(model.coefficients) && Array.isArray(model.features));
}

// The rows of the coefficient table: every nonzero coefficient of the model, and with an
// ensemble (the model's "ensemble" field) its standard deviation over the members and its
// inclusion probability; a term some members keep but the aggregate drops is listed too.
export function coefficientRows(model) {
  if (!hasCoefficients(model)) return [];
  const ensemble = model.ensemble || null;
  const std = ensemble && Array.isArray(ensemble.coefficients_std) ? ensemble.coefficients_std : null;
  const inclusion =
    ensemble && Array.isArray(ensemble.inclusion_probability) ? ensemble.inclusion_probability : null;
  const rows = [];
  model.coefficients.forEach((row, i) => {
    row.forEach((value, j) => {
      const p = inclusion ? inclusion[i][j] : null;
      if (value === 0 && !(p > 0)) return;
      rows.push({
        state: model.state_names[i],
        feature: model.features[j],
        value,
        std: std ? std[i][j] : null,
        inclusion: p,
      });
    });
  });
  return rows;
}

// Models by version, merged from any number of lists (history answers, single models);
// at most `limit`, the oldest dropped first.
export function mergeModels(byVersion, models, limit = 5000) {
  for (const m of models) {
    if (m && Number.isInteger(m.version) && m.version > 0) byVersion.set(m.version, m);
  }
  if (byVersion.size > limit) {
    const versions = [...byVersion.keys()].sort((a, b) => a - b);
    for (const v of versions.slice(0, byVersion.size - limit)) byVersion.delete(v);
  }
  return byVersion;
}

export function sortedModels(byVersion) {
  return [...byVersion.values()].sort((a, b) => a.version - b.version);
}

// x: each model's fit position (transitions stored when its window was taken); one series per
// coefficient that is nonzero in any of them (zero where a model pruned it): figure 3 of the
// study over the models seen.
export function coefficientSeries(models) {
  const fitted = models.filter(hasCoefficients);
  const x = fitted.map((m) => (m.fit && Number.isFinite(m.fit.at_transition) ? m.fit.at_transition : m.version));
  const keys = new Map(); // label -> [i, feature]
  for (const m of fitted) {
    m.coefficients.forEach((row, i) => {
      row.forEach((value, j) => {
        if (value !== 0) {
          const label = termLabel(m.state_names[i], m.features[j]);
          if (!keys.has(label)) keys.set(label, [i, m.features[j]]);
        }
      });
    });
  }
  const series = [];
  for (const [label, [i, feature]] of keys) {
    const values = fitted.map((m) => {
      const j = m.features.indexOf(feature);
      return j < 0 ? null : m.coefficients[i][j];
    });
    series.push({ label, values });
  }
  return { x, series, versions: fitted.map((m) => m.version) };
}

// x as above; one series per state: the fit's rmse of its derivative.
export function rmseSeries(models) {
  const fitted = models.filter((m) => m.fit && Array.isArray(m.fit.rmse));
  const x = fitted.map((m) => (Number.isFinite(m.fit.at_transition) ? m.fit.at_transition : m.version));
  const names = fitted.length ? fitted[fitted.length - 1].state_names : [];
  const series = names.map((name, i) => ({
    label: `(${name})'`,
    values: fitted.map((m) => (Number.isFinite(m.fit.rmse[i]) ? m.fit.rmse[i] : null)),
  }));
  return { x, series, versions: fitted.map((m) => m.version) };
}

// A dyna session's trainings (GET .../policy's training.history): x the policy version, one
// series, the trainer's surrogate return (null, a gap, where it was not finite).
export function policyReturnSeries(policy) {
  const history = policy && policy.training && Array.isArray(policy.training.history) ? policy.training.history : [];
  const x = history.map((h) => h.policy_version);
  const values = history.map((h) => (Number.isFinite(h.surrogate_return) ? h.surrogate_return : null));
  return { x, series: [{ label: "surrogate return", values }], versions: x };
}

// The facts line of a trained policy: "policy v3 · gradient · trained in model v5 · ...".
export function policyFacts(policy) {
  if (!policy) return "";
  const t = policy.training || {};
  const facts = [`policy v${policy.policy_version}`, policy.trainer, `trained in model v${policy.model_version}`];
  if (Number.isFinite(t.iterations)) facts.push(`${t.iterations} iterations`);
  if (Number.isFinite(t.surrogate_steps)) facts.push(`${t.surrogate_steps} surrogate steps`);
  if (t.surrogate_return !== undefined) facts.push(`surrogate return ${formatNumber(t.surrogate_return)}`);
  if (Number.isFinite(t.seconds)) facts.push(`${formatSeconds(t.seconds)} training`);
  return facts.filter(Boolean).join(" · ");
}

// The page's routes: "/ui" is the list, "/ui/sessions/ID" one session.
export function route(pathname) {
  const m = /^\/ui\/sessions\/([^/]+)$/.exec(pathname);
  if (m) return { view: "session", id: decodeURIComponent(m[1]) };
  return { view: "list" };
}
