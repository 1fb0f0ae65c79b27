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
    *why = "'" + std::string(text) + "' is out of range";
    return false;
  }
  if (ec != std::errc() || end != text.data() + text.size()) {
    *why = "'" + std::string(text) + "' is not a number";
    return false;
  }
  if (!std::isfinite(v)) {
    *why = "'" + std::string(text) + "' is not finite";
    return false;
  }
  *value = v;
  return true;
}

std::array<double, 2> ParsePair(const std::string& text, const std::string& field) {
  const auto comma = text.find(',');
  if (comma == std::string::npos || text.find(',', comma + 1) != std::string::npos) {
    throw std::invalid_argument(field + ": expected two numbers A,B, got '" + text + "'");
  }
  std::array<double, 2> out{};
  std::string why;
  if (!ParseFiniteNumber(std::string_view(text).substr(0, comma), &out[0], &why)) {
    throw std::invalid_argument(field + ": first value " + why);
  }
  if (!ParseFiniteNumber(std::string_view(text).substr(comma + 1), &out[1], &why)) {
    throw std::invalid_argument(field + ": second value " + why);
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

  Eigen::VectorXd x(2);
  if (options.init) {
    x << (*options.init)[0], (*options.init)[1];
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
