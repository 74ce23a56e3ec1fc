/* The metric-shaped velocity reference of step 1 (an extension of the law;
 * rled_control/controllers/parts/velocity_shaping.py has the equations, the oracle
 * rled_control/controllers/desired_current/reference.py writes them plainly):
 *
 *   Ĝ = diag(1 + c_g (δ_j/ρ_j)²) (the barrier's zones; Ĝ = I without a barrier),
 *   A = Ĵ Ĝ⁻¹ Ĵᵀ,  W = ((1 − ν) I + ν (A + λ² I)/c)⁻¹,  d = Ĝ⁻¹ Ĵᵀ W s(e),
 *   ϱ = (1 + α² ‖d‖² / ω̄²)^(−½),  p_S = ϱ d − Ĵᵀ s(e),   y += α p_S. */
#pragma once

#include "barrier.hpp"
#include "common.hpp"

#include <Eigen/Cholesky>

#include <algorithm>

#include <cmath>

namespace rled {

struct VelocityShaping {
  bool present = false;
  int n = 0, m = 0;
  double nu = 0.0, damping = 0.0, scale = 1.0, metric_gain = 0.0;
  double inverse_speed_limit = 0.0;  // 1/ω̄, 0: no governor
  /* scratch */
  std::vector<double> inverse_metric, d;
  Eigen::MatrixXd blended;
  Eigen::LDLT<Eigen::MatrixXd> ldlt;
  Eigen::VectorXd Ws, s_vector;

  /* the shaping's fields of a packed SPIDFloats (layout.hpp) */
  template <class Field>
  void read(const Floats &floats, const Field &field, int joints, int axes) {
    present = floats.flag(field.shaping_present);
    if (!present) return;
    n = joints;
    m = axes;
    nu = floats.scalar(field.shaping_nu);
    damping = floats.scalar(field.shaping_damping);
    scale = floats.scalar(field.shaping_scale);
    metric_gain = floats.scalar(field.shaping_metric_gain);
    inverse_speed_limit = floats.scalar(field.shaping_inverse_speed_limit);
    if (!(scale > 0.0)) throw std::runtime_error("velocity shaping: scale must be > 0");
    inverse_metric.resize(n);
    d.resize(n);
    blended.resize(m, m);
    ldlt = Eigen::LDLT<Eigen::MatrixXd>(m);
    Ws.resize(m);
    s_vector.resize(m);
  }

  /* y += α p_S, J = Ĵ (m, n, row-major), s = s(e) (m), JTs_plain = Ĵᵀ s (n, no barrier) */
  void add(const double *J, const double *s, const double *q, const Barrier &barrier,
           double alpha, const double *JTs_plain, double *y) {
    for (int j = 0; j < n; ++j) {
      double g = 1.0;
      if (barrier.present && metric_gain > 0.0) {
        double above = q[j] - barrier.upper_edge[j];
        above = above > 0.0 ? above * barrier.inverse_width[j] : 0.0;
        double below = barrier.lower_edge[j] - q[j];
        below = below > 0.0 ? below * barrier.inverse_width[j] : 0.0;
        const double depth = above + below;
        g = 1.0 + metric_gain * depth * depth;
      }
      inverse_metric[j] = 1.0 / g;
    }
    for (int a = 0; a < m; ++a)
      for (int b = 0; b < m; ++b) {
        double sum = 0.0;
        for (int j = 0; j < n; ++j) sum += J[a * n + j] * inverse_metric[j] * J[b * n + j];
        if (a == b) sum += damping * damping;
        blended(a, b) = (a == b ? 1.0 - nu : 0.0) + nu * sum / scale;
      }
    for (int a = 0; a < m; ++a) s_vector[a] = s[a];
    ldlt.compute(blended);
    Ws = ldlt.solve(s_vector);
    double norm2 = 0.0;
    for (int j = 0; j < n; ++j) {
      double sum = 0.0;
      for (int a = 0; a < m; ++a) sum += J[a * n + j] * Ws[a];
      d[j] = inverse_metric[j] * sum;
      norm2 += d[j] * d[j];
    }
    const double governor =
        1.0 / std::sqrt(1.0 + alpha * alpha * norm2 * inverse_speed_limit * inverse_speed_limit);
    for (int j = 0; j < n; ++j) y[j] = y[j] + alpha * (governor * d[j] - JTs_plain[j]);
  }
};

}  // namespace rled
