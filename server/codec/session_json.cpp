#include "codec/session_json.hpp"

#include <cmath>
#include <cstdio>
#include <ctime>

#include "agent/dqn.hpp"
#include "codec/kind_codecs.hpp"
#include "codec/session_config_codec.hpp"
#include "library/feature_library.hpp"

namespace sindyrl {

using namespace codec;  // NOLINT: the writers of this file's own layer

namespace {

// The fields every model report has.
json ModelHeader(const char* kind, const SessionConfig& c) {
  return {{"kind", kind}, {"state_names", c.state_names}, {"action_names", c.action_names}};
}

}  // namespace

std::string FormatTimestamp(double seconds) {
  const double whole = std::floor(seconds);
  const time_t tt = static_cast<time_t>(whole);
  int millis = static_cast<int>(std::lround((seconds - whole) * 1000.0));
  time_t shown = tt;
  if (millis >= 1000) {
    millis -= 1000;
    shown += 1;
  }
  std::tm tm{};
  gmtime_r(&shown, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, millis);
  return buf;
}

json SessionToJson(const Session& s) {
  json out = SessionConfigToJson(s.config());
  if (const FeatureLibrary* library = s.learner().library()) {
    out["model"]["library"]["dropped"] = library->dropped();
  }
  out["id"] = s.id();
  out["buffer_size"] = s.buffer_size();
  out["model_version"] = s.model_version();
  out["created_at"] = FormatTimestamp(s.created_at());
  return out;
}

json SessionSummaryToJson(const Session& s) {
  const double refit_at = s.activity().Latest().refit_at;
  const ActLatency act = s.activity().act_latency();
  const auto seconds = [&](double v) { return act.count > 0 ? json(v) : json(nullptr); };
  return {{"id", s.id()},
          {"name", s.config().name},
          {"kind", ModelKindName(s.config().model.kind)},
          {"agent", AgentKindName(s.config().agent.kind)},
          {"buffer_size", s.buffer_size()},
          {"model_version", s.model_version()},
          {"created_at", FormatTimestamp(s.created_at())},
          {"last_refit_at", refit_at > 0 ? json(FormatTimestamp(refit_at)) : json(nullptr)},
          {"act_latency",
           {{"count", act.count},
            {"last", seconds(act.last)},
            {"recent_mean", seconds(act.recent)},
            {"recent_max", seconds(act.recent_max)}}}};
}

json ModelSnapshotToJson(const ModelSnapshot& m, const SessionConfig& c, bool members) {
  json out = ModelHeader(ModelKindName(m.kind()), c);
  out["version"] = m.version;
  out["fit"] = {{"at_transition", m.at_transition}};
  if (const SparseModel* sparse = m.sparse()) AddSparseReport(*sparse, c, members, &out);
  if (const MassMatrixModel* mm = m.mass_matrix()) AddMassMatrixReport(*mm, c, members, &out);
  if (const NnModel* nn = m.nn()) AddNnReport(*nn, c, &out);
  return out;
}

std::optional<json> LearnerReportToJson(const Session& s) {
  const SessionConfig& c = s.config();
  switch (c.agent.kind) {
    case AgentKind::kMbrl:
    case AgentKind::kDyna:  // its model is a dynamics model (the policy: GET .../policy)
      return std::nullopt;
    case AgentKind::kDqn: {
      json out = ModelHeader(AgentKindName(AgentKind::kDqn), c);
      DqnStats stats;
      if (!s.learner().AgentStats(&stats)) return std::nullopt;
      AddDqnReport(stats, c, &out);
      return out;
    }
  }
  return std::nullopt;
}

}  // namespace sindyrl
