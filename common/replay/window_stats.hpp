#pragma once
// Running sufficient statistics (ΘᵀΘ, ΘᵀẊ, Σẋ², n) of a replay buffer's fit window, the most
// recent `window` transitions, so a sliding-window refit solves from them (optimizer/
// gram_stlsq.hpp) instead of re-reading the window. Rows entering are added and rows leaving
// subtracted, one rank-k update per batch; cost per transition: two library evaluations and
// two rank-1 updates' worth of flops (p² + p·nx).
//
// Subtracting accumulates rounding error that a fresh build would not have: against the
// window's own Σθ_j² it grows with the mass of all rows added and removed since the last
// build, and with the number of updates. drift() estimates that ratio,
//     drift = max_j (mass_j / G_jj) + sqrt(updates / n),
// 1 for a fresh build; Admit rebuilds from the window once it passes kMaxDrift, which under
// steady data is about every 3.5 window lengths of new transitions (an amortised extra pass).
// The Gram rule multiplies the condition number by it.
//
// With forgetting (FitRows::half_life h) the statistics are weighted, Σ 2^(−age/h)·θθᵀ: a push
// of k rows first subtracts the rows that leave the window with their current weights, then
// decays everything by 2^(−k/h) and adds the new rows with theirs ("decay, then add"). The
// rounding bookkeeping (mass) decays with them.
//
// The columns need not be a library's: a mass-matrix form keeps the statistics of its distinct
// regression columns (mechanics/mass_matrix_fit.hpp), given as a Columns builder.
//
// Not thread-safe: the session serialises writers, as for the buffer.

#include <Eigen/Dense>
#include <cstdint>
#include <functional>

#include "optimizer/gram_stlsq.hpp"
#include "replay/fit_rows.hpp"
#include "replay/replay_buffer.hpp"

namespace sindyrl {

class WindowStats {
 public:
  static constexpr double kMaxDrift = 8.0;

  // Θ (n × features) and targets (n × targets) of a batch, unweighted.
  using Columns =
      std::function<void(const TransitionBatch&, Eigen::MatrixXd* theta, Eigen::MatrixXd* y)>;

  // The rows `rows` defines (its library must outlive this object) over the most recent
  // `window` transitions of a buffer of `capacity` (window 0: all).
  WindowStats(FitRows rows, int state_dim, int64_t window, int64_t capacity);
  // Columns of another kind; `rows` gives only the weights (its library is not read).
  WindowStats(FitRows rows, Columns columns, int features, int targets, int state_dim,
              int action_dim, int64_t window, int64_t capacity);

  // Call before pushing `incoming` transitions: subtracts the rows that will leave the
  // window (they may be overwritten by the push).
  void Retire(const ReplayBuffer& buffer, int64_t incoming);
  // Call after pushing them: adds the rows that entered, and rebuilds from the window when
  // drift() has passed kMaxDrift (or everything was replaced).
  void Admit(const ReplayBuffer& buffer, int64_t pushed);
  // Recomputes the statistics from the buffer's current window.
  void Rebuild(const ReplayBuffer& buffer);

  const GramStats& stats() const { return stats_; }
  int64_t window() const { return window_; }  // effective: ≤ capacity
  int64_t samples() const { return stats_.samples; }
  double drift() const;
  int64_t rebuilds() const { return rebuilds_; }  // fresh builds so far, for tests and benches

 private:
  // Adds (sign 1) or subtracts (−1) a batch whose row i weighs weights(i).
  void Update(const TransitionBatch& batch, const Eigen::VectorXd& weights, double sign);
  void Decay(double factor);

  FitRows rows_;
  Columns columns_;
  int nx_, nu_;
  int64_t window_;
  GramStats stats_;
  Eigen::VectorXd mass_;  // Σθ_j² over every row added or removed since the last build
  int64_t updates_ = 0;
  int64_t rebuilds_ = 0;
  bool stale_ = false;  // Retire found that everything leaves: Admit rebuilds
  // No scratch is kept between calls: a thousand idle sessions would each hold a batch's Θ.
};

}  // namespace sindyrl
