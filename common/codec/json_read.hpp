#pragma once
// Reading request JSON (the daemon's, and the client's where it shares a codec) with the field's
// path in every message ("planner.horizon must be an integer, not a string"). Types, shapes and
// finiteness are checked here; ranges are the core's (SessionConfig::Validate and the options'
// Validate), and ThrowIssue puts a core FieldIssue into the request's terms.

#include <Eigen/Dense>
#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.hpp"

namespace sindyrl::codec {

using nlohmann::json;

std::string Join(const std::string& path, const std::string& key);  // "a" + "b" → "a.b"
std::string At(const std::string& path, size_t i);                  // "a" + 2 → "a[2]"
const char* TypeName(const json& v);                                // "an object", ...
// The value as the client wrote it, shortened for a message.
std::string Shown(const json& v);

// An object's fields: refuses a non-object and any key not in `allowed` (hint is appended to
// that message). A null value counts as an absent field.
class Fields {
 public:
  Fields(const json& v, std::string path, std::initializer_list<const char*> allowed,
         const std::string& hint = "");
  // The same over a list built at run time (a kind table's fields).
  Fields(const json& v, std::string path, const std::vector<const char*>& allowed,
         const std::string& hint = "");

  const json* Find(const char* key) const;
  const json& Need(const char* key) const;  // "<path>.key is required"
  bool Has(const char* key) const { return Find(key) != nullptr; }
  std::string Path(const char* key) const { return Join(path_, key); }

 private:
  const json& v_;
  std::string path_;

  void Check(const char* const* begin, const char* const* end, const std::string& hint) const;
};

double Number(const json& v, const std::string& field);  // finite
// Any integer-valued number (3.0 is accepted, 3.7 is not) that fits in an int64.
int64_t Integer(const json& v, const std::string& field);
// The same, saturated to int's range: a value past it is out of every int field's range, so
// the core's check names the field's real range (and ThrowIssue shows what was sent).
int IntegerInt(const json& v, const std::string& field);
uint64_t Unsigned(const json& v, const std::string& field);  // 0 .. 2^64 − 1
bool Bool(const json& v, const std::string& field);
std::string String(const json& v, const std::string& field);
const json& Array(const json& v, const std::string& field);
// `n` finite numbers; `what` names the session's dimension in the message ("state").
Eigen::VectorXd Vector(const json& v, const std::string& field, Eigen::Index n, const char* what);
std::vector<double> Numbers(const json& v, const std::string& field);  // any length

// Throws Error(kInvalidArgument) for a core FieldIssue whose id is a path in `body` (the
// configuration's ids are the contract's JSON paths), adding ", got <value>" when the body
// holds a number or string there.
[[noreturn]] void ThrowIssue(const FieldIssue& issue, const json& body);
// The value at a dotted/indexed path ("cost.terms[0].weight"), or null.
const json* Lookup(const json& body, const std::string& path);

// A number for a response: the value when finite, else null.
json FiniteOrNull(double value);
json VectorToJson(const Eigen::VectorXd& v);
json MatrixToJson(const Eigen::MatrixXd& m);  // rows of VectorToJson

}  // namespace sindyrl::codec
