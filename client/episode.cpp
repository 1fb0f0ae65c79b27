#include "episode.hpp"

#include <chrono>
#include <thread>

namespace sindyrl {

EpisodeRecord RunOneEpisode(const Environment& env, Controller* controller, Rng* rng, double sigma,
                            int steps, const std::function<void(int done, int total)>& progress,
                            double pace) {
  const double dt = env.dt();
  // Deadlines from the start, not sleeps per step: the time spent acting does not add up.
  const auto started = std::chrono::steady_clock::now();
  EpisodeRecord record;
  Trajectory& tr = record.trajectory;
  Eigen::VectorXd x = env.InitialState(rng);
  Eigen::VectorXd obs = env.ObserveNoisy(x, sigma, rng);
  double u_next = controller->Act(obs, 0.0);
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const double u = env.Clip(u_next);
    const Eigen::VectorXd x_next = env.Step(x, u, t);
    const Eigen::VectorXd obs_next = env.ObserveNoisy(x_next, sigma, rng);
    if (pace > 0.0) {
      std::this_thread::sleep_until(started +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>((k + 1) * dt / pace)));
    }
    record.rows.push_back({t, x, obs, u, env.StageCost(x, u, t), controller->model_version()});
    tr.t.push_back(t);
    tr.x.push_back(x);
    tr.u.push_back(u);
    const ObservedTransition transition{obs, obs_next, u, t};
    if (k + 1 < steps) {
      u_next = controller->Step(transition, (k + 1) * dt);
    } else {
      controller->Store(transition);
    }
    x = x_next;
    obs = obs_next;
    if (progress) progress(k + 1, steps);
  }
  record.rows.push_back(
      {steps * dt, x, obs, std::nullopt, std::nullopt, controller->model_version()});
  tr.t.push_back(steps * dt);
  tr.x.push_back(x);
  return record;
}

}  // namespace sindyrl
