/* The projections of the estimates onto their bounds (rled_control/controllers/parts/
 * projection.py; SP-ID's (14)-(15)): θ̂_J in its box [θ_J,min, θ_J,max], θ̂_K ≥ θ_K,min.
 * Three forms: the estimates the law uses (the state clipped), the projected rates Φ₁, Φ₂
 * (continuous time), and the digital update's clip (Controller.advance). */
#pragma once

#include "common.hpp"

namespace rled {

struct Bounds {
  std::vector<double> theta_J_min, theta_J_max;  // (l,)
  double theta_K_min = 0.0;

  /* the estimates the law uses: the state's θ̂_J (l) and θ̂_K (n) clipped to the bounds */
  void clip_estimates(int l, int n, const double *state_J, const double *state_K,
                      double *theta_J, double *theta_K) const {
    for (int k = 0; k < l; ++k) {
      double value = state_J[k];
      if (value < theta_J_min[k]) value = theta_J_min[k];
      if (value > theta_J_max[k]) value = theta_J_max[k];
      theta_J[k] = value;
    }
    for (int i = 0; i < n; ++i) {
      double value = state_K[i];
      theta_K[i] = value < theta_K_min ? theta_K_min : value;
      if (std::isnan(value)) theta_K[i] = value;
    }
  }

  /* Φ₁ (14) and Φ₂ (15): a rate that would carry an estimate on its bound outward is 0 */
  void project_rates(int l, int n, const double *theta_J, const double *theta_K,
                     double *theta_J_dot, double *theta_K_dot) const {
    for (int k = 0; k < l; ++k) {
      double rate = theta_J_dot[k];
      if ((theta_J[k] >= theta_J_max[k] && rate >= 0.0) ||
          (theta_J[k] <= theta_J_min[k] && rate <= 0.0))
        theta_J_dot[k] = 0.0;
    }
    for (int i = 0; i < n; ++i)
      if (theta_K[i] <= theta_K_min && theta_K_dot[i] <= 0.0) theta_K_dot[i] = 0.0;
  }

  /* the digital update's projection, in place: θ̂_J clipped to its box, θ̂_K to ≥ θ_K,min
   * (np.minimum / np.maximum, which keep NaN) */
  void clip_update(int l, int n, double *state_J, double *state_K) const {
    for (int k = 0; k < l; ++k) {
      double value = state_J[k];
      value = value < theta_J_max[k] ? value : (value != value ? value : theta_J_max[k]);
      value = value > theta_J_min[k] ? value : (value != value ? value : theta_J_min[k]);
      state_J[k] = value;
    }
    for (int i = 0; i < n; ++i) {
      double value = state_K[i];
      state_K[i] = value > theta_K_min ? value : (value != value ? value : theta_K_min);
    }
  }
};

}  // namespace rled
