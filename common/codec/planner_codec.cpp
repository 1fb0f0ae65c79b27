#include "codec/planner_codec.hpp"

#include <string>
#include <vector>

#include "planner/planner_kinds.hpp"

namespace sindyrl::codec {
namespace {

void ReadIlqr(const json& v, IlqrOptions* o) {
  Fields f(v, "planner.ilqr",
           {"iterations", "line_search_steps", "min_step", "regularization", "init", "warm_start"});
  if (const json* x = f.Find("iterations")) o->iterations = IntegerInt(*x, f.Path("iterations"));
  if (const json* x = f.Find("line_search_steps")) {
    o->line_search_steps = IntegerInt(*x, f.Path("line_search_steps"));
  }
  if (const json* x = f.Find("min_step")) o->min_step = Number(*x, f.Path("min_step"));
  if (const json* x = f.Find("init")) {
    const std::string name = String(*x, f.Path("init"));
    if (name == IlqrInitName(IlqrOptions::Init::kZero)) {
      o->init = IlqrOptions::Init::kZero;
    } else if (name == IlqrInitName(IlqrOptions::Init::kSampling)) {
      o->init = IlqrOptions::Init::kSampling;
    } else {
      ThrowInvalid("planner.ilqr.init must be zero or sampling, got " + Shown(*x));
    }
  }
  if (const json* x = f.Find("warm_start")) {
    const std::string name = String(*x, f.Path("warm_start"));
    if (name == IlqrWarmStartName(IlqrOptions::WarmStart::kActions)) {
      o->warm_start = IlqrOptions::WarmStart::kActions;
    } else if (name == IlqrWarmStartName(IlqrOptions::WarmStart::kPolicy)) {
      o->warm_start = IlqrOptions::WarmStart::kPolicy;
    } else {
      ThrowInvalid("planner.ilqr.warm_start must be actions or policy, got " + Shown(*x));
    }
  }
  if (const json* r = f.Find("regularization")) {
    Fields rf(*r, "planner.ilqr.regularization", {"initial", "factor", "min", "max"});
    IlqrOptions::Regularization& g = o->regularization;
    if (const json* x = rf.Find("initial")) g.initial = Number(*x, rf.Path("initial"));
    if (const json* x = rf.Find("factor")) g.factor = Number(*x, rf.Path("factor"));
    if (const json* x = rf.Find("min")) g.min = Number(*x, rf.Path("min"));
    if (const json* x = rf.Find("max")) g.max = Number(*x, rf.Path("max"));
  }
}

void ReadCem(const Fields& f, CemOptions* c) {
  if (const json* x = f.Find("iterations")) c->iterations = IntegerInt(*x, f.Path("iterations"));
  if (const json* x = f.Find("elites")) c->elites = IntegerInt(*x, f.Path("elites"));
  if (const json* x = f.Find("alpha")) c->alpha = Number(*x, f.Path("alpha"));
  if (const json* x = f.Find("init_std")) c->init_std = Number(*x, f.Path("init_std"));
  if (const json* x = f.Find("min_std")) c->min_std = Number(*x, f.Path("min_std"));
}

// The kind's own fields (its row's `fields`).
void ReadKindOptions(const Fields& f, PlannerOptions* p) {
  switch (p->kind) {
    case PlannerOptions::Kind::kRandomShooting:
      return;
    case PlannerOptions::Kind::kCem:
      ReadCem(f, &p->cem);
      return;
    case PlannerOptions::Kind::kIlqr:
      if (const json* x = f.Find("ilqr")) ReadIlqr(*x, &p->ilqr);
      return;
  }
}

void ReadUncertainty(const json& u, PlannerOptions* p) {
  Fields uf(u, "planner.uncertainty", {"mode", "particles", "kappa", "divergence"});
  if (const json* x = uf.Find("mode")) {
    const std::string name = String(*x, uf.Path("mode"));
    bool known = false;
    for (Uncertainty m :
         {Uncertainty::kAggregate, Uncertainty::kTsInf, Uncertainty::kTs1, Uncertainty::kMeanStd}) {
      if (name == UncertaintyName(m)) {
        p->uncertainty = m;
        known = true;
      }
    }
    if (!known) {
      ThrowInvalid("planner.uncertainty.mode must be aggregate, tsinf, ts1 or mean_std, got " +
                   Shown(*x));
    }
  }
  if (const json* x = uf.Find("particles")) p->particles = IntegerInt(*x, uf.Path("particles"));
  if (const json* x = uf.Find("kappa")) p->kappa = Number(*x, uf.Path("kappa"));
  if (const json* x = uf.Find("divergence")) {
    const std::string name = String(*x, uf.Path("divergence"));
    if (name == "any") {
      p->divergence = DivergencePolicy::kAnyDiverged;
    } else if (name == "drop") {
      p->divergence = DivergencePolicy::kDropDiverged;
    } else {
      ThrowInvalid("planner.uncertainty.divergence must be drop or any, got " + Shown(*x));
    }
  }
}

std::vector<const char*> CommonFields() {
  return {std::begin(kPlannerCommonFields), std::end(kPlannerCommonFields)};
}

json IlqrToJson(const IlqrOptions& il, const PlannerJsonStyle& style) {
  json out = {{"iterations", il.iterations},
              {"line_search_steps", il.line_search_steps},
              {"min_step", il.min_step},
              {"regularization",
               {{"initial", il.regularization.initial},
                {"factor", il.regularization.factor},
                {"min", il.regularization.min},
                {"max", il.regularization.max}}},
              {"init", IlqrInitName(il.init)}};
  if (style.defaults || il.warm_start != IlqrOptions::WarmStart::kActions) {
    out["warm_start"] = IlqrWarmStartName(il.warm_start);
  }
  return out;
}

void AddKindOptions(const PlannerOptions& p, const PlannerJsonStyle& style, json* planner) {
  switch (p.kind) {
    case PlannerOptions::Kind::kRandomShooting:
      return;
    case PlannerOptions::Kind::kCem:
      (*planner)["iterations"] = p.cem.iterations;
      (*planner)["elites"] = p.cem.elites;
      (*planner)["alpha"] = p.cem.alpha;
      (*planner)["init_std"] = p.cem.init_std;
      (*planner)["min_std"] = p.cem.min_std;
      return;
    case PlannerOptions::Kind::kIlqr:
      (*planner)["ilqr"] = IlqrToJson(p.ilqr, style);
      return;
  }
}

}  // namespace

void ReadPlanner(const json& v, PlannerOptions* p) {
  // Every kind's fields first, so a field no kind has is refused without a kind's hint.
  std::vector<const char*> every = CommonFields();
  for (const PlannerKindRow& r : PlannerKinds())
    every.insert(every.end(), r.fields.begin(), r.fields.end());
  Fields kinds(v, "planner", every);
  if (const json* k = kinds.Find("kind")) {
    const std::optional<PlannerOptions::Kind> kind = ParsePlannerKind(String(*k, "planner.kind"));
    if (!kind) ThrowInvalid("planner.kind must be " + PlannerKindList() + ", got " + Shown(*k));
    p->kind = *kind;
  }
  const PlannerKindRow& row = PlannerKindOf(p->kind);
  std::vector<const char*> allowed = CommonFields();
  allowed.insert(allowed.end(), row.fields.begin(), row.fields.end());
  const Fields f(v, "planner", allowed, row.refused_hint);
  if (const json* x = f.Find("integrator")) {
    const std::string name = String(*x, f.Path("integrator"));
    if (name == IntegratorName(Integrator::kRk4)) {
      p->integrator = Integrator::kRk4;
    } else if (name != IntegratorName(Integrator::kEuler)) {
      ThrowInvalid("planner.integrator must be euler or rk4, got " + Shown(*x));
    }
  }
  if (const json* u = f.Find("uncertainty")) ReadUncertainty(*u, p);
  if (const json* x = f.Find("horizon")) p->horizon = IntegerInt(*x, f.Path("horizon"));
  if (const json* x = f.Find("population")) p->population = IntegerInt(*x, f.Path("population"));
  if (const json* x = f.Find("seed")) p->seed = Unsigned(*x, f.Path("seed"));
  ReadKindOptions(f, p);
}

json PlannerToJson(const PlannerOptions& p, const PlannerJsonStyle& style) {
  json planner = {{"kind", PlannerKindName(p.kind)},
                  {"horizon", p.horizon},
                  {"population", p.population},
                  {"seed", p.seed}};
  if (style.defaults || p.integrator != Integrator::kEuler) {
    planner["integrator"] = IntegratorName(p.integrator);
  }
  if (style.uncertainty) {
    planner["uncertainty"] = {
        {"mode", UncertaintyName(p.uncertainty)},
        {"particles", p.particles},
        {"kappa", p.kappa},
        {"divergence", p.divergence == DivergencePolicy::kDropDiverged ? "drop" : "any"}};
  }
  AddKindOptions(p, style, &planner);
  return planner;
}

}  // namespace sindyrl::codec
