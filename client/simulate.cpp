#include "simulate.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "envs.hpp"

namespace sindyrl {

bool ParseFiniteNumber(std::string_view text, double* value, std::string* why) {
  auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (!text.empty() && is_space(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_space(text.back())) text.remove_suffix(1);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);  // from_chars refuses '+'
  if (text.empty()) {
    *why = "empty, expected a number";
    return false;
  }
  double v = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec == std::errc::result_out_of_range) {
    *why = std::string("'").append(text).append("' is out of range");
    return false;
  }
  if (ec != std::errc() || end != text.data() + text.size()) {
    *why = std::string("'").append(text).append("' is not a number");
    return false;
  }
  if (!std::isfinite(v)) {
    *why = std::string("'").append(text).append("' is not finite");
    return false;
  }
  *value = v;
  return true;
}

std::vector<double> ParseValues(const std::string& text, const std::string& field,
                                const std::vector<std::string>& names) {
  static const char* const kCounts[] = {"no", "one", "two", "three", "four", "five", "six"};
  static const char* const kOrdinals[] = {"first", "second", "third", "fourth", "fifth", "sixth"};
  const size_t n = names.size();
  std::vector<std::string_view> parts;
  for (size_t start = 0;;) {
    const size_t comma = text.find(',', start);
    parts.push_back(std::string_view(text).substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (parts.size() != n) {
    std::string list;
    for (const auto& name : names) list += (list.empty() ? "" : ",") + name;
    const std::string count = n < 7 ? kCounts[n] : std::to_string(n);
    throw std::invalid_argument(field + ": expected " + count + " numbers " + list + ", got '" +
                                text + "'");
  }
  std::vector<double> out(n);
  for (size_t i = 0; i < n; ++i) {
    std::string why;
    if (!ParseFiniteNumber(parts[i], &out[i], &why)) {
      const std::string which = i < 6 ? kOrdinals[i] : "value " + std::to_string(i + 1);
      throw std::invalid_argument(field + ": " + which + (i < 6 ? " value " : " ") + why);
    }
  }
  return out;
}

std::vector<double> ReadActions(const std::string& path) {
  std::ifstream file;
  std::istream* in = &std::cin;
  const std::string label = path == "-" ? "<stdin>" : path;
  if (path != "-") {
    file.open(path);
    if (!file) throw std::runtime_error("cannot read actions file '" + path + "'");
    in = &file;
  }
  std::vector<double> actions;
  std::string line;
  int number = 0;
  while (std::getline(*in, line)) {
    ++number;
    double v = 0.0;
    std::string why;
    if (!ParseFiniteNumber(line, &v, &why)) {
      throw std::runtime_error(label + " line " + std::to_string(number) + ": " + why);
    }
    actions.push_back(v);
  }
  if (in->bad()) throw std::runtime_error("error reading actions file '" + label + "'");
  return actions;
}

std::string FormatNumber(double value) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", value);
  return buf;
}

void Simulate(const SimulateOptions& options, std::ostream& out) {
  const auto env = MakeEnvironment(options.env);
  const std::vector<double> actions = ReadActions(options.actions_path);

  Eigen::VectorXd x(env->state_dim());
  if (options.init) {
    if (static_cast<int>(options.init->size()) != env->state_dim()) {
      throw std::invalid_argument("--init: " + env->name() + "'s state has " +
                                  std::to_string(env->state_dim()) + " values");
    }
    for (int i = 0; i < env->state_dim(); ++i) x(i) = (*options.init)[i];
  } else {
    Rng rng(options.seed);
    x = env->InitialState(&rng);
  }

  std::ostringstream csv;
  csv << "t";
  for (const auto& n : env->state_names()) csv << ',' << n;
  csv << ",u";
  for (const auto& n : env->extra_columns()) csv << ',' << n;
  csv << '\n';

  auto row = [&](int k, std::optional<double> u) {
    const double t = k * env->dt();
    csv << FormatNumber(t);
    for (Eigen::Index i = 0; i < x.size(); ++i) csv << ',' << FormatNumber(x(i));
    csv << ',';
    if (u) csv << FormatNumber(*u);
    for (const auto& e : env->Extras(x, u, t)) {
      csv << ',';
      if (e) csv << FormatNumber(*e);
    }
    csv << '\n';
  };

  for (size_t k = 0; k < actions.size(); ++k) {
    const double u = env->Clip(actions[k]);
    row(static_cast<int>(k), u);
    x = env->Step(x, u, static_cast<double>(k) * env->dt());
  }
  row(static_cast<int>(actions.size()), std::nullopt);
  out << csv.str();  // all or nothing: an error above leaves stdout empty
}

}  // namespace sindyrl
