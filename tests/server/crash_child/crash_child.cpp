// store_crash_child DATA_DIR FSYNC KILL_AT MODE ACKS_FILE [TRACE_FILE]
//
// The daemon without its sockets: the store (with FaultyFileOps), the registry, the Api and
// the router that sindyrld composes, running the crash workload (tests/support/
// crash_workload.hpp). It SIGKILLs itself right after file operation KILL_AT (MODE "after"),
// or halfway through it when it is a write (MODE "torn"); KILL_AT 0 runs to the end. Each
// answer is appended to ACKS_FILE, one line per request, before the next request is sent, so
// the file holds exactly what was acknowledged: `ack STEP STATUS ID BODY` and then, for a
// session that still exists, `model STEP NAME STATUS BODY` (GET .../model, which writes
// nothing). At the end: `done BOUNDARIES`. TRACE_FILE gets one line per file operation.

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>

#include "../../support/crash_workload.hpp"
#include "../../support/faulty_file_ops.hpp"
#include "api/api.hpp"
#include "app/router.hpp"
#include "spdlog/spdlog.h"
#include "store/session_store.hpp"

namespace {

using nlohmann::json;

void AppendLine(int fd, const std::string& line) {
  const std::string text = line + "\n";
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(fd, text.data() + done, text.size() - done);
    if (n <= 0) std::exit(3);
    done += static_cast<size_t>(n);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: %s DATA_DIR FSYNC KILL_AT after|torn ACKS_FILE [TRACE]\n",
                 argv[0]);
    return 2;
  }
  spdlog::set_level(spdlog::level::warn);
  sindyrl_test::FaultyFileOps ops;
  const std::string mode = argv[4];
  ops.KillAt(std::atoi(argv[3]), mode == "torn" ? sindyrl_test::FaultyFileOps::Kill::kTornWrite
                                                : sindyrl_test::FaultyFileOps::Kill::kAfter);
  ops.trace = argc > 6;
  const int acks = open(argv[5], O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (acks < 0) return 3;

  sindyrl::StoreOptions so;
  so.dir = argv[1];
  so.fsync = *sindyrl::ParseFsyncPolicy(argv[2]);
  so.snapshot_min_bytes = 1;  // --snapshot-bytes 1: compact as soon as the rules allow
  so.file_ops = &ops;
  sindyrl::RegistryOptions ro;
  ro.store = std::make_shared<sindyrl::SessionStore>(so);
  sindyrl::SessionRegistry registry(ro);
  sindyrl::Metrics metrics;
  sindyrl::Api api(&registry, &metrics);
  sindyrl::Router router(&api, &metrics, &registry);
  const auto send = [&](const std::string& method, const std::string& path,
                        const std::string& body) {
    sindyrl::HttpRequest r;
    r.method = method;
    r.path = path;
    r.body = body;
    if (!body.empty()) r.content_length = body.size();
    r.tenant = sindyrl::kAnonymousTenant;
    router.Match(r);
    return router.Handle(r);
  };

  std::map<std::string, std::string> ids;  // session name → id
  const auto steps = sindyrl_test::CrashWorkload();
  for (size_t i = 0; i < steps.size(); ++i) {
    const sindyrl_test::CrashStep& s = steps[i];
    std::string path = "/v1/sessions";
    if (!s.route.empty()) path += "/" + ids[s.session] + (s.route == "delete" ? "" : s.route);
    const sindyrl::HttpResponse r = send(s.method, path, s.body.is_null() ? "" : s.body.dump());
    if (s.route.empty() && r.status == 201) ids[s.session] = json::parse(r.body)["id"];
    AppendLine(acks, "ack " + std::to_string(i) + " " + std::to_string(r.status) + " " +
                         ids[s.session] + " " +
                         (r.body.empty() ? "{}" : json::parse(r.body).dump()));
    if (s.route == "delete" && r.status == 204) {
      ids.erase(s.session);
      continue;
    }
    if (!ids.count(s.session)) continue;
    const sindyrl::HttpResponse m = send("GET", "/v1/sessions/" + ids[s.session] + "/model", "");
    AppendLine(acks, "model " + std::to_string(i) + " " + s.session + " " +
                         std::to_string(m.status) + " " + json::parse(m.body).dump());
  }
  AppendLine(acks, "done " + std::to_string(ops.boundaries()));
  if (ops.trace) {
    std::ofstream trace(argv[6]);
    for (const std::string& line : ops.log) trace << line << "\n";
  }
  return 0;
}
