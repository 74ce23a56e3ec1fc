/* The saturations s(e) and s'(e) of SP-ID (rled_control/controllers/parts/saturation.py:
 * Tanh, LinearSaturation). */
#pragma once

#include "common.hpp"

namespace rled {

/* Saturation codes of rled_control.compiled.describe. */
enum SaturationCode { TANH = 0, LINEAR_SATURATION = 1 };

struct Saturation {
  int code = TANH;
  double gamma = 0.0, knee = 0.0;  // LinearSaturation's γ and knee; unused by tanh

  /* s(e) and s'(e), m entries each */
  void apply(int m, const double *e, double *s, double *s_prime) const {
    if (code == TANH) {
      for (int i = 0; i < m; ++i) {
        double t = std::tanh(e[i]);
        s[i] = t;
        s_prime[i] = 1.0 - t * t;
      }
      return;
    }
    double a = knee * gamma;
    double width = gamma - a;
    for (int i = 0; i < m; ++i) {
      double magnitude = std::fabs(e[i]);
      double r = magnitude < a ? magnitude : a;  // np.minimum
      if (std::isnan(magnitude)) r = magnitude;
      double d = magnitude - a;  // np.clip(·, 0, w)
      if (d < 0.0) d = 0.0;
      if (d > width) d = width;
      double sign = e[i] > 0.0 ? 1.0 : (e[i] < 0.0 ? -1.0 : (e[i] == 0.0 ? 0.0 : e[i]));
      s[i] = sign * (r + d - d * d / (2.0 * width));
      s_prime[i] = 1.0 - d / width;
    }
  }
};

}  // namespace rled
