#pragma once
// A ring of the most recent `capacity` transitions (x, u, x_next, t). Not thread-safe: the
// session serialises writers; fits copy out a window first.

#include <Eigen/Dense>
#include <cstdint>
#include <span>
#include <vector>

namespace sindyrl {

struct Transition {
  Eigen::VectorXd x;
  Eigen::VectorXd u;
  Eigen::VectorXd x_next;
  double t = 0.0;
};

// A window of transitions as matrices, oldest first (one transition per row).
struct TransitionBatch {
  Eigen::MatrixXd x, u, x_next;
  Eigen::VectorXd t;
  int rows() const { return static_cast<int>(x.rows()); }
};

class ReplayBuffer {
 public:
  ReplayBuffer(int state_dim, int action_dim, int64_t capacity);

  void Push(const Transition& transition);
  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  int64_t total_pushed() const { return total_; }  // all transitions ever pushed
  bool empty() const { return size_ == 0; }
  // Time of the newest transition (requires !empty()).
  double last_t() const;

  // The most recent min(n, size()) transitions (n ≤ 0: all), oldest first.
  TransitionBatch Recent(int64_t n) const;
  // Transition i, 0 = oldest stored.
  Transition At(int64_t i) const;

  // Flat rows (x, u, x_next, t: stride() doubles each), the layout the store writes.
  static int Stride(int state_dim, int action_dim) { return 2 * state_dim + action_dim + 1; }
  int stride() const { return stride_; }
  // Appends to `out` the rows of stored transitions [first, first + count), oldest first.
  void CopyRows(int64_t first, int64_t count, std::vector<double>* out) const;
  // Replaces the contents with the last min(capacity, rows) of `rows` (oldest first) and sets
  // total_pushed() (≥ the rows kept): a restored buffer.
  void Restore(std::span<const double> rows, int64_t total_pushed);
  void Restore(std::vector<double>&& rows, int64_t total_pushed);  // takes the storage

 private:
  int nx_, nu_;
  int64_t capacity_;
  int64_t size_ = 0;
  int64_t head_ = 0;  // next slot to write
  int64_t total_ = 0;
  int stride_;  // nx + nu + nx + 1 doubles per transition
  std::vector<double> data_;
};

}  // namespace sindyrl
