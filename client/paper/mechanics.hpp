#pragma once
// The report's "Mass-matrix models": the cart-pole and the cart-double-pendulum fitted through the
// API in the explicit and the mass-matrix form on the same random transitions, judged on held-out
// data (mechanics_fit.hpp), and the mass-matrix equations' terms beside the true ones with the
// physical constants read off them.

#include <ostream>
#include <string>
#include <vector>

#include "paper/mechanics_fit.hpp"
#include "paper/schedule.hpp"

namespace sindyrl {

// The fits the paper runs beside the jobs (none unless a cart-pole or cart-double-pendulum row
// is among them), seeds 0..seeds−1 of each setting.
std::vector<MechanicsFitOptions> MechanicsFitPlan(const std::vector<Job>& jobs, int seeds);
void WriteMassMatrixModels(const std::vector<Job>& jobs, const std::vector<MechanicsFit>& fits,
                           std::ostream& md);
// The summary's line ("" when no fit ran).
std::string MassMatrixHeadline(const std::vector<MechanicsFit>& fits);

}  // namespace sindyrl
