#include "paper/dyna.hpp"

#include <cmath>

#include "envs.hpp"
#include "names.hpp"
#include "paper/beyond.hpp"
#include "paper/gradient.hpp"
#include "paper/stats.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

bool IsDyna(const Experiment& e) { return e.agent.rfind(names::kDyna, 0) == 0; }

// The rows beside dyna's on its environments: the planners and the oracle, as run elsewhere.
bool IsReference(const Experiment& e) {
  static const char* kIds[] = {"gym-pendulum-sindy-cem", "gym-pendulum-sindy-ilqr",
                               "gym-pendulum-oracle",    "gym-pendulum-oracle-ilqr",
                               "cartpole-sindy-ilqr",    "oscillator-sindy"};
  for (const char* id : kIds) {
    if (e.id == id) return true;
  }
  return false;
}

// Mean (± std) over the runs of one value per run; "—" when there is none.
std::string MeanCell(const std::vector<double>& v, int digits) {
  if (v.empty()) return "—";
  const Stats s = Summarize(v);
  return Fixed(s.mean, digits) + (v.size() > 1 ? " ± " + Fixed(s.std, digits) : "");
}

// How a dyna row reads: Pendulum-v1's returns by episode (the headline is the return and the
// pole need not stay up), the tracking MSE, or the swing-ups that stay up.
enum class DynaCell { kReturns, kTracking, kStaysUp };

DynaCell CellOf(const std::string& env) {
  const EnvReport r = ReportOf(env);
  if (r.headline == EnvReport::Headline::kTrackingMse) return DynaCell::kTracking;
  if (r.headline == EnvReport::Headline::kReturn && !r.stays_upright) return DynaCell::kReturns;
  return DynaCell::kStaysUp;
}

std::string ResultCell(const Experiment& e, const std::vector<const Job*>& runs) {
  std::vector<double> first, later, from, mse;
  int n = 0, up = 0;
  const DynaCell cell = CellOf(e.env);
  for (const Job* j : runs) {
    if (!j->result) continue;
    ++n;
    const RunResult& r = *j->result;
    if (cell == DynaCell::kReturns) {
      first.push_back(MeanReturn(r, 1, 1));
      if (r.episodes.size() >= 2) later.push_back(MeanReturn(r, 2, 5));
    } else if (cell == DynaCell::kTracking) {
      const json& s = r.episodes.back().summary;
      if (s.contains("tracking_mse") && s["tracking_mse"].is_number()) {
        mse.push_back(s["tracking_mse"].get<double>());
      }
    } else {
      const int64_t steps = StepsUntilUpright(r);
      if (steps >= 0) {
        ++up;
        from.push_back(static_cast<double>(steps));
      }
    }
  }
  if (!n) return "—";
  if (cell == DynaCell::kReturns) {
    return "ep. 1: " + MeanCell(first, 1) + "; ep. 2–5: " + MeanCell(later, 1);
  }
  if (cell == DynaCell::kTracking) return "tracking MSE " + MeanCell(mse, 3);
  std::string out = std::to_string(up) + " of " + std::to_string(n) + " up and staying up";
  if (!from.empty()) out += ", from step " + Fixed(Summarize(from).mean, 0) + " on average";
  return out;
}

// A number of every run's GET .../policy (summary "policy"), at a JSON pointer.
std::vector<double> PolicyValues(const std::vector<const Job*>& runs, const std::string& pointer) {
  std::vector<double> out;
  for (const Job* j : runs) {
    if (!j->result || !j->result->summary.contains("policy")) continue;
    const json p = j->result->summary["policy"];
    const json::json_pointer ptr(pointer);
    if (p.contains(ptr) && p[ptr].is_number()) out.push_back(p[ptr].get<double>());
  }
  return out;
}

// Return per episode (mean over seeds): the learning curve against real steps.
void LearningCurves(const std::vector<Job>& jobs, const std::vector<size_t>& rows,
                    std::ostream& md) {
  const auto& ex = Experiments();
  md << "\nPendulum-v1, return per episode (mean over seeds; 200 real steps an episode; the "
        "best achievable mean return from random starts is about "
     << Fixed(kPendulumV1Best, 0)
     << "):\n\n| experiment | ep. 1 | ep. 2 | ep. 3 | ep. 4 | ep. 5 |\n"
     << "|---|---|---|---|---|---|\n";
  for (size_t i : rows) {
    if (CellOf(ex[i].env) != DynaCell::kReturns) continue;
    md << "| `" << ex[i].id << "` |";
    for (size_t e = 1; e <= 5; ++e) {
      std::vector<double> v;
      for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
        if (j->result && j->result->episodes.size() >= e) v.push_back(MeanReturn(*j->result, e, e));
      }
      md << " " << (v.empty() ? "—" : Fixed(Summarize(v).mean, 1)) << " |";
    }
    md << "\n";
  }
}

// The sparse policy of each dyna row's first run, as GET .../policy prints it.
void SparseEquations(const std::vector<Job>& jobs, const std::vector<size_t>& rows,
                     std::ostream& md) {
  const auto& ex = Experiments();
  bool any = false;
  for (size_t i : rows) {
    if (!IsDyna(ex[i])) continue;
    for (const Job* j : JobsOf(jobs, static_cast<int>(i))) {
      if (!j->result || !j->result->summary.contains("policy")) continue;
      const json p = j->result->summary["policy"];
      if (!p.contains("sparse") || !p["sparse"].is_object()) break;
      if (!any)
        md << "\nThe sparse policies (seed " << j->seed << " of each row, its last training):\n\n";
      any = true;
      md << "- `" << ex[i].id << "` (" << p["sparse"].value("nonzero", 0) << " terms): ";
      for (const json& eq : p["sparse"]["equations"]) md << "`" << eq.get<std::string>() << "` ";
      md << "\n";
      break;
    }
  }
}

}  // namespace

void WriteDynaPolicies(const std::vector<Job>& jobs, std::ostream& md) {
  const auto& ex = Experiments();
  std::vector<size_t> rows;
  bool dyna = false;
  for (size_t i : ExperimentsIn(jobs)) {
    if (IsDyna(ex[i]) || IsReference(ex[i])) rows.push_back(i);
    dyna = dyna || IsDyna(ex[i]);
  }
  if (!dyna) return;
  md << "\n## Policies learned in the model\n\n"
     << "agent.kind dyna: the session's SINDy model, refit online as SINDy-RL's, and after each "
        "refit a policy trained further in the new model (synchronously, so a run is "
        "reproducible); `dyna` acts with the policy's mean action, `dyna-guided` seeds the "
        "planner with the policy's rollout. Before the first trained policy the planner acts. "
        "Surrogate steps and training seconds are the session's totals (`GET .../policy`); "
        "the sparse policy's return is in the model, beside the network's on the same starts. "
        "The rows' settings (client/envs/) were chosen on seeds 100–104. Acting alone "
        "costs microseconds (`docs/performance.md`); a run's wall time is its trainings'.\n\n"
     << "| experiment | agent | result | surrogate steps | training s | wall ms per real step "
        "(training included) | sparse terms | sparse / network return (model) |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (size_t i : rows) {
    const auto runs = JobsOf(jobs, static_cast<int>(i));
    md << "| `" << ex[i].id << "` | " << ex[i].title << " | " << ResultCell(ex[i], runs) << " | "
       << MeanCell(PolicyValues(runs, "/training/surrogate_steps"), 0) << " | "
       << MeanCell(PolicyValues(runs, "/training/seconds"), 1) << " | "
       << MeanCell(MsPerEnvStep(runs), 2) << " | "
       << MeanCell(PolicyValues(runs, "/sparse/nonzero"), 1) << " | "
       << MeanCell(PolicyValues(runs, "/sparse/surrogate_return"), 1) << " / "
       << MeanCell(PolicyValues(runs, "/sparse/network_return"), 1) << " |\n";
  }
  LearningCurves(jobs, rows, md);
  SparseEquations(jobs, rows, md);
}

std::string DynaHeadline(const std::vector<Job>& jobs) {
  const int k = ExperimentIndex("gym-pendulum-dyna");
  if (k < 0) return "";
  std::vector<double> later;
  for (const Job* j : JobsOf(jobs, k)) {
    if (j->result && j->result->episodes.size() >= 5) later.push_back(MeanReturn(*j->result, 2, 5));
  }
  if (later.empty()) return "";
  return "a policy trained in the SINDy model scores " + Fixed(Summarize(later).mean, 1) +
         " on Pendulum-v1's episodes 2–5 (best achievable ≈ " + Fixed(kPendulumV1Best, 0) + ")";
}

}  // namespace sindyrl
