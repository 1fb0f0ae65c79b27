// What the page computes from the API's JSON (server/ui/format.mjs): the coefficient table,
// with the ensemble's uncertainty when the model has it, the plotted series, merging history,
// the routes. Run: node --test.

import assert from "node:assert/strict";
import { test } from "node:test";

import * as fmt from "../../server/ui/format.mjs";

function model(version, at, coefficients, extra = {}) {
  return {
    version,
    kind: "sindy",
    state_names: ["p", "v"],
    action_names: ["u"],
    features: ["1", "p", "v", "u"],
    coefficients,
    equations: [],
    fit: { at_transition: at, rmse: [0.1 * version, 0.2 * version], nonzero: 3 },
    ...extra,
  };
}

const m1 = model(1, 100, [[0, 0, 1, 0], [0, -1, -0.5, 1]]);
const m2 = model(2, 110, [[0, 0, 1, 0], [0, -2, 0, 1]]);

test("the coefficient table lists the nonzero terms", () => {
  const rows = fmt.coefficientRows(m2);
  assert.deepEqual(
    rows.map((r) => [fmt.termLabel(r.state, r.feature), r.value, r.std, r.inclusion]),
    [
      ["(p)' v", 1, null, null],
      ["(v)' p", -2, null, null],
      ["(v)' u", 1, null, null],
    ],
  );
});

test("with an ensemble: each coefficient's std and inclusion, and terms only members keep", () => {
  const ensemble = {
    n_models: 20,
    aggregate: "median",
    coefficients_std: [[0, 0, 0.01, 0], [0, 0.05, 0.02, 0.03]],
    inclusion_probability: [[0, 0, 1, 0], [0, 1, 0.3, 1]],
  };
  const rows = fmt.coefficientRows(model(3, 120, [[0, 0, 1, 0], [0, -2, 0, 1]], { ensemble }));
  assert.deepEqual(
    rows.map((r) => [fmt.termLabel(r.state, r.feature), r.value, r.std, r.inclusion]),
    [
      ["(p)' v", 1, 0.01, 1],
      ["(v)' p", -2, 0.05, 1],
      ["(v)' v", 0, 0.02, 0.3], // the median drops it, 30 % of the members keep it
      ["(v)' u", 1, 0.03, 1],
    ],
  );
});

test("models without coefficients (nn, dqn) have no table and no series", () => {
  const nn = { version: 1, kind: "nn", features: null, coefficients: null, equations: null };
  assert.deepEqual(fmt.coefficientRows(nn), []);
  assert.deepEqual(fmt.coefficientSeries([nn]).series, []);
});

test("a series per coefficient nonzero in any model, zero where one pruned it", () => {
  const s = fmt.coefficientSeries([m1, m2]);
  assert.deepEqual(s.x, [100, 110]);
  assert.deepEqual(s.versions, [1, 2]);
  assert.deepEqual(
    s.series.map((x) => [x.label, x.values]),
    [
      ["(p)' v", [1, 1]],
      ["(v)' p", [-1, -2]],
      ["(v)' v", [-0.5, 0]],
      ["(v)' u", [1, 1]],
    ],
  );
  const r = fmt.rmseSeries([m1, m2]);
  assert.deepEqual(r.series.map((x) => x.label), ["(p)'", "(v)'"]);
  assert.deepEqual(r.series[1].values, [0.2, 0.4]);
});

test("merging keeps one model per version, oldest dropped past the limit", () => {
  const byVersion = new Map();
  fmt.mergeModels(byVersion, [m2, m1, m2, { version: 0 }, null]);
  assert.deepEqual(fmt.sortedModels(byVersion).map((m) => m.version), [1, 2]);
  fmt.mergeModels(byVersion, [model(3, 120, m2.coefficients)], 2);
  assert.deepEqual(fmt.sortedModels(byVersion).map((m) => m.version), [2, 3]);
});

test("durations, ages and numbers as the page prints them", () => {
  assert.equal(fmt.formatSeconds(0.00081), "0.81 ms");
  assert.equal(fmt.formatSeconds(0.0123), "12.3 ms");
  assert.equal(fmt.formatSeconds(1.5), "1.50 s");
  assert.equal(fmt.formatSeconds(null), fmt.kNone);
  const now = Date.parse("2024-05-01T12:00:00.000Z");
  assert.equal(fmt.formatAgo("2024-05-01T11:59:55.000Z", now), "5 s ago");
  assert.equal(fmt.formatAgo("2024-05-01T11:57:00.000Z", now), "3 min ago");
  assert.equal(fmt.formatAgo(null, now), fmt.kNone);
  assert.equal(fmt.formatNumber(-1.98312), "-1.9831");
  assert.equal(fmt.formatNumber(0.0000123), "1.230e-5");
  assert.equal(fmt.formatNumber(0), "0.0000");
});

test("routes", () => {
  assert.deepEqual(fmt.route("/ui"), { view: "list" });
  assert.deepEqual(fmt.route("/ui/sessions/ab%2Fc"), { view: "session", id: "ab/c" });
  assert.deepEqual(fmt.route("/ui/sessions/a/b"), { view: "list" });
});

test("a dyna session's policy: its surrogate return per training and its facts", () => {
  const policy = {
    policy_version: 3,
    model_version: 5,
    trainer: "gradient",
    training: {
      iterations: 21,
      surrogate_steps: 67200,
      surrogate_return: -12.5,
      seconds: 1.5,
      history: [
        { policy_version: 1, model_version: 1, surrogate_return: -80.25, seconds: 0.5 },
        { policy_version: 2, model_version: 3, surrogate_return: null, seconds: 0.5 },
        { policy_version: 3, model_version: 5, surrogate_return: -12.5, seconds: 0.5 },
      ],
    },
  };
  assert.deepEqual(fmt.policyReturnSeries(policy), {
    x: [1, 2, 3],
    series: [{ label: "surrogate return", values: [-80.25, null, -12.5] }],
    versions: [1, 2, 3],
  });
  assert.deepEqual(fmt.policyReturnSeries(null), {
    x: [],
    series: [{ label: "surrogate return", values: [] }],
    versions: [],
  });
  assert.equal(
    fmt.policyFacts(policy),
    "policy v3 · gradient · trained in model v5 · 21 iterations · 67200 surrogate steps · " +
      "surrogate return -12.5000 · 1.50 s training",
  );
  assert.equal(fmt.policyFacts(null), "");
});
