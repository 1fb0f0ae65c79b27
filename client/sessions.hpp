#pragma once
// `sindyrl sessions --server URL`: the sessions of every node behind a sindyrl proxy
// (docker/nginx.conf), or of one daemon. Through the proxy, GET /v1/sessions answers with one
// node's list only; this asks GET /v1/nodes for the node names, then each node by its per-node
// path /nodes/NAME/v1/sessions. A daemon without a proxy answers /v1/nodes with 404: then its
// own GET /v1/sessions is the whole list.

#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace sindyrl {

struct SessionsOptions {
  std::string server;  // http://HOST:PORT of the proxy or of a daemon
  bool json = false;   // one JSON document instead of the table
};

struct NodeSessions {
  std::optional<std::string> node;  // none: a single daemon, not behind a proxy
  bool ok = false;
  nlohmann::json sessions = nlohmann::json::array();  // the node's session summaries, when ok
  int status = 0;                                     // when not ok: HTTP status (0: no answer)
  std::string error;                                  // when not ok: the error message
};

// Every node's list, in the proxy's order. Throws ApiError when the server itself cannot be
// asked (no answer to /v1/nodes, or a single daemon whose list fails).
std::vector<NodeSessions> CollectSessions(const std::string& server);

// Prints the lists on `out` (a table, or JSON with --json) and returns the exit status: 0 when
// every node answered, 1 when some did not (the others are still printed; `err` says which).
int PrintSessions(const SessionsOptions& options, std::ostream& out, std::ostream& err);

}  // namespace sindyrl
