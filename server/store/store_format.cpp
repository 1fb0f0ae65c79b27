#include "store/store_format.hpp"

#include <algorithm>

namespace sindyrl::store {

void Fail(const std::string& message) { throw Error(ErrorCode::kInternal, message); }

std::string LogName(uint64_t g) { return "log-" + std::to_string(g) + ".bin"; }
std::string SnapshotName(uint64_t g) { return "snapshot-" + std::to_string(g) + ".bin"; }

std::optional<uint64_t> Generation(const std::string& name, const std::string& prefix) {
  if (name.size() <= prefix.size() + 4 || name.compare(0, prefix.size(), prefix) != 0 ||
      name.compare(name.size() - 4, 4, ".bin") != 0) {
    return std::nullopt;
  }
  const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - 4);
  if (digits.empty() || digits.size() > 18 ||
      !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return std::nullopt;
  }
  return std::stoull(digits);
}

void PutMatrix(ByteWriter* w, const Eigen::MatrixXd& m) {
  w->Put<uint32_t>(static_cast<uint32_t>(m.rows()));
  w->Put<uint32_t>(static_cast<uint32_t>(m.cols()));
  w->PutDoubles(m.data(), static_cast<size_t>(m.size()));
}

Eigen::MatrixXd GetMatrix(ByteReader* r) {
  const auto rows = r->Get<uint32_t>();
  const auto cols = r->Get<uint32_t>();
  r->Require(static_cast<uint64_t>(rows) * cols, sizeof(double));
  Eigen::MatrixXd m(rows, cols);
  r->GetDoubles(m.data(), static_cast<size_t>(m.size()));
  return m;
}

void PutVector(ByteWriter* w, const Eigen::VectorXd& v) {
  w->Put<uint32_t>(static_cast<uint32_t>(v.size()));
  w->PutDoubles(v.data(), static_cast<size_t>(v.size()));
}

Eigen::VectorXd GetVector(ByteReader* r) {
  const auto n = r->Get<uint32_t>();
  r->Require(n, sizeof(double));
  Eigen::VectorXd v(n);
  r->GetDoubles(v.data(), n);
  return v;
}

void PutStrings(ByteWriter* w, const std::vector<std::string>& s) {
  w->Put<uint32_t>(static_cast<uint32_t>(s.size()));
  for (const auto& x : s) w->PutString(x);
}

std::vector<std::string> GetStrings(ByteReader* r) {
  const auto n = r->Get<uint32_t>();
  r->Require(n, 4);  // each at least its length field
  std::vector<std::string> out;
  out.reserve(n);
  for (uint32_t i = 0; i < n; ++i) out.push_back(r->GetString());
  return out;
}

void PutRows(ByteWriter* w, const double* rows, int64_t count, int stride) {
  w->Put<uint32_t>(static_cast<uint32_t>(count));
  w->Put<uint32_t>(static_cast<uint32_t>(stride));
  w->PutDoubles(rows, static_cast<size_t>(count * stride));
}

std::string EncodeTransitions(std::span<const Transition> batch, int nx, int nu) {
  const int stride = ReplayBuffer::Stride(nx, nu);
  std::vector<double> rows;
  rows.reserve(batch.size() * static_cast<size_t>(stride));
  for (const Transition& tr : batch) {
    rows.insert(rows.end(), tr.x.data(), tr.x.data() + nx);
    rows.insert(rows.end(), tr.u.data(), tr.u.data() + nu);
    rows.insert(rows.end(), tr.x_next.data(), tr.x_next.data() + nx);
    rows.push_back(tr.t);
  }
  ByteWriter w;
  PutRows(&w, rows.data(), static_cast<int64_t>(batch.size()), stride);
  return std::move(w.str());
}

int64_t DecodeRows(std::string_view payload, int stride, const std::string& where,
                   std::vector<double>* rows) {
  ByteReader r(payload, where);
  const auto count = r.Get<uint32_t>();
  const auto got = r.Get<uint32_t>();
  if (static_cast<int>(got) != stride) {
    Fail(where + ": transitions of " + std::to_string(got) + " values; this session's have " +
         std::to_string(stride));
  }
  const size_t n = static_cast<size_t>(count) * static_cast<size_t>(stride);
  const size_t old = rows->size();
  if (n > r.remaining() / sizeof(double)) Fail(where + ": a transitions record is cut short");
  rows->resize(old + n);
  r.GetDoubles(rows->data() + old, n);
  if (!r.done()) Fail(where + ": a transitions record is longer than its contents");
  return count;
}

}  // namespace sindyrl::store
