#include "replay/replay_buffer.hpp"

#include <algorithm>

#include "core/error.hpp"

namespace sindyrl {

ReplayBuffer::ReplayBuffer(int state_dim, int action_dim, int64_t capacity)
    : nx_(state_dim),
      nu_(action_dim),
      capacity_(capacity),
      stride_(2 * state_dim + action_dim + 1) {
  if (capacity < 1) ThrowInvalid("buffer.capacity must be at least 1");
  // Grow on demand: a large capacity costs nothing until it is used.
}

void ReplayBuffer::Push(const Transition& tr) {
  if (tr.x.size() != nx_ || tr.x_next.size() != nx_ || tr.u.size() != nu_) {
    throw Error(ErrorCode::kInternal, "ReplayBuffer::Push: wrong transition sizes");
  }
  const size_t slot = static_cast<size_t>(head_) * static_cast<size_t>(stride_);
  if (data_.size() < slot + static_cast<size_t>(stride_)) data_.resize(slot + stride_);
  double* p = data_.data() + slot;
  std::copy(tr.x.data(), tr.x.data() + nx_, p);
  std::copy(tr.u.data(), tr.u.data() + nu_, p + nx_);
  std::copy(tr.x_next.data(), tr.x_next.data() + nx_, p + nx_ + nu_);
  p[stride_ - 1] = tr.t;
  head_ = (head_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
  ++total_;
}

double ReplayBuffer::last_t() const {
  const int64_t last = (head_ + capacity_ - 1) % capacity_;
  return data_[static_cast<size_t>(last * stride_ + stride_ - 1)];
}

Transition ReplayBuffer::At(int64_t i) const {
  const int64_t slot = (head_ - size_ + i + capacity_ * 2) % capacity_;
  const double* p = data_.data() + slot * stride_;
  Transition tr;
  tr.x = Eigen::Map<const Eigen::VectorXd>(p, nx_);
  tr.u = Eigen::Map<const Eigen::VectorXd>(p + nx_, nu_);
  tr.x_next = Eigen::Map<const Eigen::VectorXd>(p + nx_ + nu_, nx_);
  tr.t = p[stride_ - 1];
  return tr;
}

TransitionBatch ReplayBuffer::Recent(int64_t n) const {
  const int64_t m = (n <= 0 || n > size_) ? size_ : n;
  TransitionBatch b;
  b.x.resize(m, nx_);
  b.u.resize(m, nu_);
  b.x_next.resize(m, nx_);
  b.t.resize(m);
  for (int64_t r = 0; r < m; ++r) {
    const int64_t slot = (head_ - m + r + capacity_ * 2) % capacity_;
    const double* p = data_.data() + slot * stride_;
    for (int j = 0; j < nx_; ++j) b.x(r, j) = p[j];
    for (int j = 0; j < nu_; ++j) b.u(r, j) = p[nx_ + j];
    for (int j = 0; j < nx_; ++j) b.x_next(r, j) = p[nx_ + nu_ + j];
    b.t(r) = p[stride_ - 1];
  }
  return b;
}

void ReplayBuffer::CopyRows(int64_t first, int64_t count, std::vector<double>* out) const {
  if (first < 0 || count < 0 || first + count > size_) {
    throw Error(ErrorCode::kInternal, "ReplayBuffer::CopyRows: out of range");
  }
  out->reserve(out->size() + static_cast<size_t>(count * stride_));
  for (int64_t i = first; i < first + count; ++i) {
    const int64_t slot = (head_ - size_ + i + capacity_ * 2) % capacity_;
    const double* p = data_.data() + slot * stride_;
    out->insert(out->end(), p, p + stride_);
  }
}

void ReplayBuffer::Restore(std::vector<double>&& rows, int64_t total_pushed) {
  if (rows.size() % static_cast<size_t>(stride_) != 0) {
    throw Error(ErrorCode::kInternal, "ReplayBuffer::Restore: a partial row");
  }
  const auto n = static_cast<int64_t>(rows.size() / static_cast<size_t>(stride_));
  const int64_t kept = std::min(n, capacity_);
  if (total_pushed < kept) {
    throw Error(ErrorCode::kInternal, "ReplayBuffer::Restore: fewer pushed than held");
  }
  rows.erase(rows.begin(), rows.begin() + static_cast<std::ptrdiff_t>((n - kept) * stride_));
  data_ = std::move(rows);
  if (data_.capacity() > data_.size() + data_.size() / 4) data_.shrink_to_fit();
  size_ = kept;
  head_ = kept % capacity_;
  total_ = total_pushed;
}

void ReplayBuffer::Restore(std::span<const double> rows, int64_t total_pushed) {
  Restore(std::vector<double>(rows.begin(), rows.end()), total_pushed);
}

}  // namespace sindyrl
