#include "sessions.hpp"

#include <algorithm>
#include <cctype>
#include <iomanip>

#include "http_client.hpp"

namespace sindyrl {

using nlohmann::json;

namespace {

// Node names go into a path: hold them to what sindyrld --node-id accepts.
bool ValidNodeName(const std::string& name) {
  return !name.empty() && name.size() <= 32 &&
         std::all_of(name.begin(), name.end(),
                     [](unsigned char c) { return std::isalnum(c) != 0; });
}

std::vector<std::string> NodeNames(const json& body) {
  if (!body.is_object() || !body.contains("nodes") || !body["nodes"].is_array()) {
    throw ApiError(200, "invalid_response", "GET /v1/nodes: the answer has no array 'nodes'");
  }
  std::vector<std::string> names;
  for (const json& n : body["nodes"]) {
    if (!n.is_string() || !ValidNodeName(n.get<std::string>())) {
      throw ApiError(200, "invalid_response",
                     "GET /v1/nodes: " + n.dump() + " is not a node name (letters and digits)");
    }
    names.push_back(n.get<std::string>());
  }
  return names;
}

json SessionsOf(const json& body, const std::string& path) {
  if (!body.is_object() || !body.contains("sessions") || !body["sessions"].is_array()) {
    throw ApiError(200, "invalid_response", "GET " + path + ": the answer has no array 'sessions'");
  }
  return body["sessions"];
}

std::string Text(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return "-";
  return v.dump();
}

}  // namespace

std::vector<NodeSessions> CollectSessions(const std::string& server) {
  HttpClient http(server);
  std::vector<std::string> names;
  try {
    names = NodeNames(http.Get("/v1/nodes"));
  } catch (const ApiError& e) {
    if (e.status() != 404) throw;
    // No proxy: a daemon's own list is all of it.
    NodeSessions single;
    single.sessions = SessionsOf(http.Get("/v1/sessions"), "/v1/sessions");
    single.ok = true;
    return {single};
  }
  std::vector<NodeSessions> nodes;
  for (const std::string& name : names) {
    NodeSessions n;
    n.node = name;
    const std::string path = "/nodes/" + name + "/v1/sessions";
    try {
      n.sessions = SessionsOf(http.Get(path), path);
      n.ok = true;
    } catch (const ApiError& e) {
      n.status = e.status();
      n.error = e.what();
    }
    nodes.push_back(std::move(n));
  }
  return nodes;
}

int PrintSessions(const SessionsOptions& options, std::ostream& out, std::ostream& err) {
  const std::vector<NodeSessions> nodes = CollectSessions(options.server);
  const bool all_ok =
      std::all_of(nodes.begin(), nodes.end(), [](const NodeSessions& n) { return n.ok; });
  for (const NodeSessions& n : nodes) {
    if (!n.ok)
      err << "sindyrl: node " << n.node.value_or("-") << " did not answer: " << n.error << "\n";
  }

  if (options.json) {
    json list = json::array();
    for (const NodeSessions& n : nodes) {
      json item = {{"node", n.node ? json(*n.node) : json(nullptr)}, {"ok", n.ok}};
      if (n.ok) {
        item["sessions"] = n.sessions;
      } else {
        item["status"] = n.status;
        item["error"] = n.error;
      }
      list.push_back(std::move(item));
    }
    out << json{{"server", options.server}, {"nodes", list}}.dump() << "\n";
    return all_ok ? 0 : 1;
  }

  static const std::vector<std::pair<std::string, std::string>> kColumns = {
      {"NODE", ""},
      {"ID", "id"},
      {"NAME", "name"},
      {"MODEL", "kind"},
      {"AGENT", "agent"},
      {"BUFFER", "buffer_size"},
      {"VERSION", "model_version"},
      {"CREATED", "created_at"}};
  std::vector<std::vector<std::string>> rows;
  for (const NodeSessions& n : nodes) {
    if (!n.ok) continue;
    for (const json& s : n.sessions) {
      std::vector<std::string> row;
      for (const auto& [title, key] : kColumns) {
        if (key.empty()) {
          row.push_back(n.node.value_or("-"));
        } else {
          row.push_back(s.is_object() && s.contains(key) ? Text(s[key]) : "-");
        }
      }
      rows.push_back(std::move(row));
    }
  }
  std::vector<size_t> width;
  for (const auto& [title, key] : kColumns) width.push_back(title.size());
  for (const auto& row : rows) {
    for (size_t c = 0; c < row.size(); ++c) width[c] = std::max(width[c], row[c].size());
  }
  const auto print_row = [&](const std::vector<std::string>& row) {
    for (size_t c = 0; c < row.size(); ++c) {
      out << (c + 1 < row.size()
                  ? std::string(row[c]) + std::string(width[c] - row[c].size() + 2, ' ')
                  : row[c]);
    }
    out << "\n";
  };
  std::vector<std::string> header;
  for (const auto& [title, key] : kColumns) header.push_back(title);
  print_row(header);
  for (const auto& row : rows) print_row(row);

  size_t total = 0;
  std::string per_node;
  for (const NodeSessions& n : nodes) {
    if (!n.node) continue;
    per_node += (per_node.empty() ? "" : ", ") + *n.node + " ";
    if (n.ok) {
      per_node += std::to_string(n.sessions.size());
    } else {
      per_node += "unavailable";
    }
  }
  for (const NodeSessions& n : nodes) total += n.ok ? n.sessions.size() : 0;
  if (nodes.size() == 1 && !nodes[0].node) {
    out << total << " session" << (total == 1 ? "" : "s") << " (one daemon)\n";
  } else {
    out << total << " session" << (total == 1 ? "" : "s") << " on " << nodes.size() << " node"
        << (nodes.size() == 1 ? "" : "s") << ": " << per_node << "\n";
  }
  return all_ok ? 0 : 1;
}

}  // namespace sindyrl
