/* The joint-limit barrier of SP-ID (rled_control/controllers/parts/limit_avoidance.py,
 * LimitAvoidance.inside_zone and .terms): ∇𝓑(q) and diag(∇²𝓑(q)) inside the zones. */
#pragma once

#include "common.hpp"

namespace rled {

struct Barrier {
  bool present = false;
  std::vector<double> upper_edge, lower_edge, inverse_width, strength;  // (n,)

  /* whether some joint is inside a zone */
  bool active(int n, const double *q) const {
    if (!present) return false;
    bool inside = false;
    for (int i = 0; i < n; ++i)
      if (q[i] > upper_edge[i] || q[i] < lower_edge[i]) inside = true;
    return inside;
  }

  /* the gradient ∇𝓑(q) and the curvature diag(∇²𝓑(q)) (n each) */
  void terms(int n, const double *q, double *gradient, double *curvature) const {
    for (int i = 0; i < n; ++i) {
      double above = q[i] - upper_edge[i];
      above = (above > 0.0 ? above : (above != above ? above : 0.0)) * inverse_width[i];
      double below = lower_edge[i] - q[i];
      below = (below > 0.0 ? below : (below != below ? below : 0.0)) * inverse_width[i];
      gradient[i] = strength[i] * (above * above - below * below);
      curvature[i] = 2.0 * strength[i] * (above + below) * inverse_width[i];
    }
  }
};

}  // namespace rled
