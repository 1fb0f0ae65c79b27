#include "codec/json_read.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sindyrl::codec {

std::string Join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string At(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

const char* TypeName(const json& v) {
  switch (v.type()) {
    case json::value_t::object:
      return "an object";
    case json::value_t::array:
      return "an array";
    case json::value_t::string:
      return "a string";
    case json::value_t::boolean:
      return "a boolean";
    case json::value_t::null:
      return "null";
    default:
      return "a number";
  }
}

std::string Shown(const json& v) {
  std::string s = v.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

Fields::Fields(const json& v, std::string path, std::initializer_list<const char*> allowed,
               const std::string& hint)
    : v_(v), path_(std::move(path)) {
  Check(allowed.begin(), allowed.end(), hint);
}

Fields::Fields(const json& v, std::string path, const std::vector<const char*>& allowed,
               const std::string& hint)
    : v_(v), path_(std::move(path)) {
  Check(allowed.data(), allowed.data() + allowed.size(), hint);
}

void Fields::Check(const char* const* begin, const char* const* end,
                   const std::string& hint) const {
  if (!v_.is_object()) {
    ThrowInvalid((path_.empty() ? std::string("the body") : path_) + " must be an object, not " +
                 TypeName(v_));
  }
  for (const auto& item : v_.items()) {
    const std::string& key = item.key();  // not a structured binding: clang 14 cannot capture one
    const bool known = std::any_of(begin, end, [&](const char* a) { return key == a; });
    if (!known) {
      ThrowInvalid(Join(path_, ShownText(key, 40)) + " is not a known field" + hint);
    }
  }
}

const json* Fields::Find(const char* key) const {
  const auto it = v_.find(key);
  if (it == v_.end() || it->is_null()) return nullptr;
  return &*it;
}

const json& Fields::Need(const char* key) const {
  const json* v = Find(key);
  if (!v) ThrowInvalid(Path(key) + " is required");
  return *v;
}

double Number(const json& v, const std::string& field) {
  if (!v.is_number()) ThrowInvalid(field + " must be a number, not " + TypeName(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) ThrowInvalid(field + " must be a finite number");
  return d;
}

int64_t Integer(const json& v, const std::string& field) {
  if (!v.is_number()) ThrowInvalid(field + " must be an integer, not " + TypeName(v));
  if (v.is_number_unsigned()) {
    const uint64_t u = v.get<uint64_t>();
    if (u > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
      ThrowInvalid(field + " must be an integer, got " + Shown(v));
    }
    return static_cast<int64_t>(u);
  }
  if (v.is_number_integer()) return v.get<int64_t>();
  const double d = v.get<double>();
  if (!std::isfinite(d) || std::floor(d) != d || std::fabs(d) > 9007199254740992.0) {
    ThrowInvalid(field + " must be an integer, got " + Shown(v));
  }
  return static_cast<int64_t>(d);
}

int IntegerInt(const json& v, const std::string& field) {
  const int64_t n = Integer(v, field);
  return static_cast<int>(
      std::clamp<int64_t>(n, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
}

uint64_t Unsigned(const json& v, const std::string& field) {
  const std::string range = " from 0 to 18446744073709551615";
  if (!v.is_number()) ThrowInvalid(field + " must be an integer" + range + ", not " + TypeName(v));
  if (v.is_number_unsigned()) return v.get<uint64_t>();
  if (v.is_number_integer()) {
    // Text parses non-negative integers as unsigned; a value built in code may be signed.
    if (v.get<int64_t>() >= 0) return static_cast<uint64_t>(v.get<int64_t>());
    ThrowInvalid(field + " must be an integer" + range + ", got " + Shown(v));
  }
  const double d = v.get<double>();
  if (!std::isfinite(d) || std::floor(d) != d || d < 0 || d > 9007199254740992.0) {
    ThrowInvalid(field + " must be an integer" + range + ", got " + Shown(v));
  }
  return static_cast<uint64_t>(d);
}

bool Bool(const json& v, const std::string& field) {
  if (!v.is_boolean()) ThrowInvalid(field + " must be true or false, not " + TypeName(v));
  return v.get<bool>();
}

std::string String(const json& v, const std::string& field) {
  if (!v.is_string()) ThrowInvalid(field + " must be a string, not " + TypeName(v));
  return v.get<std::string>();
}

const json& Array(const json& v, const std::string& field) {
  if (!v.is_array()) ThrowInvalid(field + " must be an array, not " + TypeName(v));
  return v;
}

Eigen::VectorXd Vector(const json& v, const std::string& field, Eigen::Index n, const char* what) {
  Array(v, field);
  if (static_cast<Eigen::Index>(v.size()) != n) {
    ThrowInvalid(field + " has " + std::to_string(v.size()) + " values; this session's " + what +
                 " has " + std::to_string(n));
  }
  Eigen::VectorXd out(n);
  for (Eigen::Index i = 0; i < n; ++i) out(i) = Number(v[static_cast<size_t>(i)], At(field, i));
  return out;
}

std::vector<double> Numbers(const json& v, const std::string& field) {
  Array(v, field);
  std::vector<double> out;
  out.reserve(v.size());
  for (size_t i = 0; i < v.size(); ++i) out.push_back(Number(v[i], At(field, i)));
  return out;
}

const json* Lookup(const json& body, const std::string& path) {
  const json* node = &body;
  size_t pos = 0;
  while (pos < path.size() && node) {
    if (path[pos] == '[') {
      const size_t close = path.find(']', pos);
      if (close == std::string::npos || !node->is_array()) return nullptr;
      const size_t i = std::stoul(path.substr(pos + 1, close - pos - 1));
      node = i < node->size() ? &(*node)[i] : nullptr;
      pos = close + 1;
    } else {
      if (path[pos] == '.') ++pos;
      const size_t end = path.find_first_of(".[", pos);
      const std::string key = path.substr(pos, end == std::string::npos ? end : end - pos);
      if (!node->is_object()) return nullptr;
      const auto it = node->find(key);
      node = it == node->end() ? nullptr : &*it;
      pos = end == std::string::npos ? path.size() : end;
    }
  }
  return node;
}

void ThrowIssue(const FieldIssue& issue, const json& body) {
  std::string message = issue.Sentence();
  if (issue.show_value && !issue.field.empty()) {
    const json* v = Lookup(body, issue.field);
    if (v && v->is_number()) message += ", got " + Shown(*v);
  }
  ThrowInvalid(message);
}

json FiniteOrNull(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

json VectorToJson(const Eigen::VectorXd& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(FiniteOrNull(v(i)));
  return out;
}

json MatrixToJson(const Eigen::MatrixXd& m) {
  json out = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) out.push_back(VectorToJson(m.row(i).transpose()));
  return out;
}

}  // namespace sindyrl::codec
