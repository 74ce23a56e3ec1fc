/* The moving set-point of step 1 on a believed path (an extension of the law;
 * rled_control/controllers/parts/reference_path.py, whose module docstring has the equations,
 * and the oracle rled_control/controllers/desired_current/reference.py, which this follows
 * operation by operation):
 *
 *   X_r(τ) = X_d + (h(q_p(τ), θ_p) − h(q_p(T*), θ_p)),   Ẋ_r(τ) = Ĵ(q_p(τ), θ_p) q̇_p(τ),
 *   p_N = k_N c(τ) (I − Ĵ⁺Ĵ)(q − q_p(τ)),  Ĵ⁺ = Ĵᵀ(ĴĴᵀ)⁻¹ at Ĵ(q, θ̂_J),  c = [τ < T*],
 *
 * with q_p the cubic Hermite spline of _hermite there (the same segment search, the same
 * formula in the same order), h and Ĵ the regressor's compiled position and Jacobian at θ_p.
 * For τ ≥ T*, q_p is the last knot and q̇_p = 0 exactly, so X_r = X_d and Ẋ_r = 0 to the bit. */
#pragma once

#include "common.hpp"

#include <Eigen/LU>

#include <algorithm>

namespace rled {

struct ReferencePath {
  bool present = false;
  int n = 0, m = 0, knots = 0;
  bool feed_forward = false;  // φ
  double null_space_gain = 0.0;  // k_N
  std::vector<double> theta, times, positions, velocities;  // θ_p (l), t_k, q_k, q̇_k (row-major)
  std::vector<double> end_position;  // h(q_p(T*), θ_p) (m)
  TwoArgument position_function = nullptr, jacobian_function = nullptr;
  /* the path at the last evaluate(): q_p, q̇_p (n), X_r, Ẋ_r (m), c */
  std::vector<double> q_p, q_p_dot, X_r, X_r_dot;
  double c = 0.0;
  /* scratch */
  std::vector<double> h_p, J_p;
  Eigen::MatrixXd JJt;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  Eigen::VectorXd Jdq, solved;

  /* the knots read from a packed SPIDFloats (layout.hpp) of `count` knots, n joints, m axes */
  template <class Field>
  void read(const Floats &floats, const Field &field, int count, int joints, int axes,
            TwoArgument position, TwoArgument jacobian) {
    if (count == 0) return;
    if (count < 2) throw std::runtime_error("reference path: at least 2 knots expected");
    present = true;
    knots = count;
    n = joints;
    m = axes;
    feed_forward = floats.flag(field.path_feed_forward);
    null_space_gain = floats.scalar(field.path_null_space_gain);
    theta = floats.vector(field.path_theta_J);
    times = floats.vector(field.path_times);
    positions = floats.vector(field.path_positions);
    velocities = floats.vector(field.path_velocities);
    for (int k = 1; k < knots; ++k)
      if (!(times[k] > times[k - 1]))
        throw std::runtime_error("reference path: knot times not strictly increasing");
    position_function = position;
    jacobian_function = jacobian;
    for (auto *buffer : {&q_p, &q_p_dot}) buffer->resize(n);
    for (auto *buffer : {&X_r, &X_r_dot, &h_p, &end_position}) buffer->resize(m);
    J_p.resize(m * n);
    JJt.resize(m, m);
    lu = Eigen::PartialPivLU<Eigen::MatrixXd>(m);
    Jdq.resize(m);
    solved.resize(m);
    // h(q_p(T*), θ_p): the path after its last knot is that knot
    position_function(positions.data() + (knots - 1) * n, theta.data(), end_position.data());
  }

  /* q_p(τ), q̇_p(τ) into q_p, q_p_dot (reference_path._hermite) */
  void hermite(double tau) {
    const double first = times[0], end = times[knots - 1];
    double clipped = std::min(std::max(tau, first), end);  // np.clip
    // np.searchsorted(times, clipped, side="right") − 1, clipped to [0, K − 2]
    int segment = (int)(std::upper_bound(times.begin(), times.end(), clipped) - times.begin()) - 1;
    segment = std::min(std::max(segment, 0), knots - 2);
    const double start = times[segment];
    const double h = times[segment + 1] - start;
    const double s = (clipped - start) / h;
    const double s2 = s * s, s3 = s * s * s;
    const double *q0 = positions.data() + segment * n, *q1 = q0 + n;
    const double *rate0 = velocities.data() + segment * n, *rate1 = rate0 + n;
    const bool after = tau >= end, before = tau <= first;
    for (int i = 0; i < n; ++i) {
      const double v0 = rate0[i] * h, v1 = rate1[i] * h;
      double q = (2 * s3 - 3 * s2 + 1) * q0[i] + (s3 - 2 * s2 + s) * v0;
      q = q + (3 * s2 - 2 * s3) * q1[i] + (s3 - s2) * v1;
      double qd = (6 * s2 - 6 * s) * q0[i] + (3 * s2 - 4 * s + 1) * v0;
      qd = (qd + (6 * s - 6 * s2) * q1[i] + (3 * s2 - 2 * s) * v1) / h;
      if (after) {
        q = positions[(knots - 1) * n + i];
      } else if (before) {
        q = positions[i];
      }
      q_p[i] = q;
      q_p_dot[i] = (after || before) ? 0.0 : qd;
    }
  }

  /* q_p, q̇_p, X_r, Ẋ_r and c at the clock τ, for the target X_d */
  void evaluate(double tau, const double *target) {
    hermite(tau);
    position_function(q_p.data(), theta.data(), h_p.data());
    jacobian_function(q_p.data(), theta.data(), J_p.data());
    for (int i = 0; i < m; ++i) {
      X_r[i] = target[i] + (h_p[i] - end_position[i]);
      double sum = 0.0;
      for (int j = 0; j < n; ++j) sum += J_p[i * n + j] * q_p_dot[j];
      X_r_dot[i] = sum;
    }
    c = tau < times[knots - 1] ? 1.0 : 0.0;
  }

  /* whether p_N is on at the last evaluate(): k_N > 0, a redundant arm, before T* */
  bool null_space_active() const { return null_space_gain > 0.0 && n > m && c > 0.0; }

  /* (I − Ĵᵀ(ĴĴᵀ)⁻¹Ĵ)(q − q_p) into out (n), Ĵ = J (m, n, row-major) */
  void null_space(const double *J, const double *q, double *out) {
    Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
        jacobian(J, m, n);
    for (int i = 0; i < n; ++i) out[i] = q[i] - q_p[i];
    Eigen::Map<const Eigen::VectorXd> difference(out, n);
    JJt.noalias() = jacobian * jacobian.transpose();
    Jdq.noalias() = jacobian * difference;
    lu.compute(JJt);
    solved = lu.solve(Jdq);
    for (int i = 0; i < n; ++i) {
      double sum = 0.0;
      for (int k = 0; k < m; ++k) sum += J[k * n + i] * solved[k];
      out[i] = out[i] - sum;
    }
  }
};

}  // namespace rled
