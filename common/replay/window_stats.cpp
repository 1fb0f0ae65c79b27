#include "replay/window_stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"

namespace sindyrl {

WindowStats::WindowStats(FitRows rows, int state_dim, int64_t window, int64_t capacity)
    : WindowStats(
          rows,
          [rows](const TransitionBatch& b, Eigen::MatrixXd* theta, Eigen::MatrixXd* y) {
            rows.Build(b, theta, y);
          },
          rows.library ? rows.library->size() : 0, state_dim, state_dim,
          rows.library ? rows.library->num_variables() - state_dim : 0, window, capacity) {}

WindowStats::WindowStats(FitRows rows, Columns columns, int features, int targets, int state_dim,
                         int action_dim, int64_t window, int64_t capacity)
    : rows_(std::move(rows)),
      columns_(std::move(columns)),
      nx_(state_dim),
      nu_(action_dim),
      window_(window > 0 ? std::min(window, capacity) : capacity) {
  if (!columns_ || features < 1 || targets < 1 || window_ < 1 || state_dim < 1 || action_dim < 0 ||
      !(rows_.dt > 0)) {
    throw Error(ErrorCode::kInternal, "WindowStats: bad arguments");
  }
  stats_.gram.setZero(features, features);
  stats_.cross.setZero(features, targets);
  stats_.yy.setZero(targets);
  mass_.setZero(features);
}

void WindowStats::Update(const TransitionBatch& batch, const Eigen::VectorXd& weights,
                         double sign) {
  if (batch.rows() == 0) return;
  Eigen::MatrixXd theta, y;
  columns_(batch, &theta, &y);
  if (rows_.half_life) {
    const Eigen::VectorXd s = weights.cwiseSqrt();
    theta = s.asDiagonal() * theta;
    y = s.asDiagonal() * y;
  }
  stats_.gram.selfadjointView<Eigen::Lower>().rankUpdate(theta.transpose(), sign);
  stats_.gram.triangularView<Eigen::StrictlyUpper>() = stats_.gram.transpose();
  stats_.cross.noalias() += sign * (theta.transpose() * y);
  stats_.yy += sign * y.colwise().squaredNorm().transpose();
  stats_.samples += sign > 0 ? batch.rows() : -batch.rows();
  mass_ += theta.colwise().squaredNorm().transpose();
  ++updates_;
}

void WindowStats::Retire(const ReplayBuffer& buffer, int64_t incoming) {
  const int64_t held = std::min(window_, buffer.size());
  if (held != stats_.samples) {
    throw Error(ErrorCode::kInternal, "WindowStats: out of step with the buffer");
  }
  if (incoming >= window_) {  // the whole window is replaced: rebuild instead
    stale_ = true;
    return;
  }
  const int64_t leaving = std::max<int64_t>(0, held + incoming - window_);
  if (leaving == 0) return;
  TransitionBatch out;
  out.x.resize(leaving, nx_);
  out.u.resize(leaving, nu_);
  out.x_next.resize(leaving, nx_);
  out.t.resize(leaving);
  const int64_t first = buffer.size() - held;  // oldest row of the window
  Eigen::VectorXd weights(leaving);
  for (int64_t k = 0; k < leaving; ++k) {
    const Transition tr = buffer.At(first + k);
    out.x.row(k) = tr.x.transpose();
    out.u.row(k) = tr.u.transpose();
    out.x_next.row(k) = tr.x_next.transpose();
    out.t(k) = tr.t;
    weights(k) = rows_.Weight(static_cast<double>(held - 1 - k));  // its age now
  }
  Update(out, weights, -1.0);
}

void WindowStats::Decay(double factor) {
  if (factor == 1.0) return;
  stats_.gram *= factor;
  stats_.cross *= factor;
  stats_.yy *= factor;
  mass_ *= factor;
}

void WindowStats::Admit(const ReplayBuffer& buffer, int64_t pushed) {
  if (stale_) {
    Rebuild(buffer);
    return;
  }
  // Every row in the window grew `pushed` older; the new ones have ages pushed − 1, ..., 0.
  Decay(rows_.Weight(static_cast<double>(pushed)));
  const TransitionBatch fresh = buffer.Recent(std::min(pushed, window_));
  Eigen::VectorXd weights(fresh.rows());
  for (int i = 0; i < fresh.rows(); ++i) {
    weights(i) = rows_.Weight(static_cast<double>(fresh.rows() - 1 - i));
  }
  Update(fresh, weights, 1.0);
  if (drift() > kMaxDrift) Rebuild(buffer);
}

void WindowStats::Rebuild(const ReplayBuffer& buffer) {
  const TransitionBatch window = buffer.Recent(window_);
  Eigen::MatrixXd theta, y;
  columns_(window, &theta, &y);
  rows_.Weigh(&theta, &y);
  stats_ = GramStats::FromData(theta, y);
  mass_ = stats_.gram.diagonal();
  updates_ = 0;
  stale_ = false;
  ++rebuilds_;
}

double WindowStats::drift() const {
  if (stats_.samples <= 0) return 1.0;
  double ratio = 1.0;
  for (Eigen::Index j = 0; j < mass_.size(); ++j) {
    const double g = stats_.gram(j, j);
    if (g > 0) {
      ratio = std::max(ratio, mass_(j) / g);
    } else if (mass_(j) > 0) {
      return std::numeric_limits<double>::infinity();  // cancelled to nothing: rebuild
    }
  }
  return ratio + std::sqrt(static_cast<double>(updates_) / static_cast<double>(stats_.samples));
}

}  // namespace sindyrl
