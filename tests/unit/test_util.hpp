#pragma once
// Helpers shared by the core's unit tests: fixture loading and matrix conversions.

#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/error.hpp"

namespace sindyrl::test {

inline nlohmann::json LoadFixture(const std::string& file) {
  const std::string path = std::string(SINDYRL_TEST_DATA_DIR) + "/" + file;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open fixture " + path);
  return nlohmann::json::parse(in);
}

inline Eigen::VectorXd ToVector(const nlohmann::json& j) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (size_t i = 0; i < j.size(); ++i) v(static_cast<Eigen::Index>(i)) = j[i].get<double>();
  return v;
}

inline Eigen::MatrixXd ToMatrix(const nlohmann::json& rows) {
  const auto n = static_cast<Eigen::Index>(rows.size());
  const auto m = n ? static_cast<Eigen::Index>(rows[0].size()) : 0;
  Eigen::MatrixXd out(n, m);
  for (Eigen::Index i = 0; i < n; ++i) out.row(i) = ToVector(rows[i]).transpose();
  return out;
}

// Largest |a - b| / max(1, |b|): an absolute check for small entries, relative for large.
inline double MaxScaledDiff(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return HUGE_VAL;
  if (a.size() == 0) return 0.0;
  return ((a - b).array().abs() / b.array().abs().max(1.0)).maxCoeff();
}

inline std::string Str(const Eigen::MatrixXd& m) {
  std::ostringstream os;
  os.precision(17);
  os << m;
  return os.str();
}

// Runs f, expecting Error(kInvalidArgument); returns its message ("" if nothing was thrown or
// another error was).
template <typename F>
std::string InvalidMessage(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.code() == ErrorCode::kInvalidArgument ? std::string(e.what()) : std::string();
  }
  return "";
}

}  // namespace sindyrl::test
