#pragma once
// Two state components that embed an angle as (cos θ, sin θ). Rollouts put each pair back on
// the unit circle after every step, angle costs read θ = atan2(sin, cos), the midpoint of a pair
// is taken on the circle, and a library may use cos² + sin² = 1 to leave terms out.

namespace sindyrl {

struct AnglePair {
  int cos_index = 0;
  int sin_index = 1;
};

}  // namespace sindyrl
