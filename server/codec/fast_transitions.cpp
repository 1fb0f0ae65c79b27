#include "codec/fast_transitions.hpp"

#include <simdjson.h>

#include <cmath>
#include <optional>

namespace sindyrl {

namespace dom = simdjson::dom;

namespace {

// A JSON number as the general path reads it. nlohmann keeps an integer token as an integer
// and converts it to double as simdjson rounds. Signed zeros agree too ("-0" is the integer 0
// in both), but the DOM keeps no token to check that against, so −0.0 is left to the general
// path, as is anything that is not a finite number.
bool ReadNumber(dom::element v, double* out) {
  double d = 0.0;
  if (v.get_double().get(d) || !std::isfinite(d)) return false;
  if (d == 0.0 && std::signbit(d)) return false;
  *out = d;
  return true;
}

bool ReadVector(dom::element v, Eigen::Index n, Eigen::VectorXd* out) {
  dom::array list;
  if (v.get_array().get(list) || static_cast<Eigen::Index>(list.size()) != n) return false;
  out->resize(n);
  Eigen::Index i = 0;
  for (dom::element e : list) {
    if (!ReadNumber(e, &(*out)(i++))) return false;
  }
  return true;
}

enum Key { kX, kU, kXNext, kT, kOther };

Key KeyOf(std::string_view key) {
  if (key == "x") return kX;
  if (key == "u") return kU;
  if (key == "x_next") return kXNext;
  if (key == "t") return kT;
  return kOther;
}

bool ReadTransition(dom::object object, const SessionConfig& c, TransitionsRequest* out) {
  Transition tr;
  bool seen[4] = {false, false, false, false};
  for (dom::key_value_pair field : object) {
    const Key key = KeyOf(field.key);
    if (key == kOther || seen[key]) return false;  // unknown or repeated
    seen[key] = true;
    bool ok = false;
    switch (key) {
      case kX:
        ok = ReadVector(field.value, c.state_dim(), &tr.x);
        break;
      case kU:
        ok = ReadVector(field.value, c.action_dim(), &tr.u);
        break;
      case kXNext:
        ok = ReadVector(field.value, c.state_dim(), &tr.x_next);
        break;
      case kT:
        ok = ReadNumber(field.value, &tr.t);
        break;
      case kOther:
        break;
    }
    if (!ok) return false;
  }
  if (!seen[kX] || !seen[kU] || !seen[kXNext]) return false;
  out->batch.push_back(std::move(tr));
  out->has_t.push_back(seen[kT]);
  return true;
}

// Bodies up to this size are parsed with the thread's parser.
constexpr size_t kThreadParserBytes = 1u << 20;

}  // namespace

std::optional<TransitionsRequest> FastParseTransitions(std::string_view body,
                                                       const SessionConfig& config) {
  // One parser per thread: it keeps its buffers from request to request. The DOM parser
  // picks the CPU's best implementation at run time (the On-Demand one is fixed at compile
  // time, and the portable build would get its scalar fallback).
  // A body past kThreadParserBytes gets a parser of its own, freed with it: the thread's
  // would keep buffers of that body's size for the thread's life.
  thread_local dom::parser thread_parser;
  std::optional<dom::parser> own;
  dom::parser& parser = body.size() > kThreadParserBytes ? own.emplace() : thread_parser;
  // The general path refuses a NUL anywhere; simdjson is not relied on to agree.
  if (body.find('\0') != std::string_view::npos) return std::nullopt;
  dom::element doc;
  if (parser.parse(body.data(), body.size()).get(doc)) return std::nullopt;
  dom::object root;
  if (doc.get_object().get(root) || root.size() != 1) return std::nullopt;
  const dom::key_value_pair field = *root.begin();
  dom::array list;
  if (field.key != "transitions" || field.value.get_array().get(list) || list.size() == 0) {
    return std::nullopt;
  }
  TransitionsRequest out;
  out.batch.reserve(list.size());
  out.has_t.reserve(list.size());
  for (dom::element element : list) {
    dom::object object;
    if (element.get_object().get(object) || !ReadTransition(object, config, &out)) {
      return std::nullopt;
    }
  }
  return out;
}

}  // namespace sindyrl
