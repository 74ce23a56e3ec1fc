/* The SP-ID law (rled_control/controllers/spid/law.py, SPIDController.step and .advance):
 * the task-space PID with its filtered velocity (9)-(11), the kinematic and torque-constant
 * adaptation (12)-(15) with the composite term, the desired current's rate, and the voltage
 * law (36) with the actuator adaptation (37)-(40). The saturation, the barrier, the
 * projections, the reference path and the velocity shaping are their own parts (saturation.hpp,
 * barrier.hpp, projection.hpp, reference_path.hpp, velocity_shaping.hpp). */
#pragma once

#include "barrier.hpp"
#include "controller.hpp"
#include "projection.hpp"
#include "reference_path.hpp"
#include "saturation.hpp"
#include "velocity_shaping.hpp"

namespace rled {

struct SPID : ControllerKernel {
  int n, m, l;
  TwoArgument jacobian_function, regressor_function, position_function;
  FourArgument jacobian_dot_function;
  OneArgument position_regressor_function;
  bool adapt;
  bool composite;  // the composite kinematic term −L₁ Y_hᵀ Γ ε of (12) (Γ > 0 somewhere)
  Saturation saturation;
  double k_p, alpha;
  std::vector<double> K_v, K_I, Lambda, K_D, L_1, L_2, L_L, L_R, L_E, L_N;
  Bounds bounds;
  std::vector<double> target;
  std::vector<double> Gamma;
  Barrier barrier;
  ReferencePath path;  // the moving set-point (an extension); path.present false: X_d
  VelocityShaping shaping;  // α p_S in y (an extension); shaping.present false: none
  /* layout of the state (SPIDState); at_tau: the path's clock τ, after θ̂_K (with a path) */
  int at_v, at_z, at_J, at_K, at_tau, at_L, at_R, at_E, at_N;
  /* scratch */
  std::vector<double> theta_J, theta_K, e, s, s_prime, J, JTs, Y, J_dot, w, w_dot, minus_inverse_K,
      curvature, Jqd, gradient, believed, Y_h, weighted_error, null_space, JTs_plain;

  /* ints: n, m, l, adapt, saturation code, barrier flag, composite flag, the reference path's
   * knots k (0: no path); pointers: position, jacobian, regressor, jacobian_dot,
   * position_regressor. floats: layout::SPIDFloats at k
   * (rled_control.compiled.packing.SPID_FLOATS). */
  SPID(const long long *ints, std::ptrdiff_t int_count, const long long *pointers,
       const double *data, std::ptrdiff_t count) {
    if (int_count != 8) throw std::runtime_error("SP-ID description: 8 integers expected");
    n = (int)ints[0];
    m = (int)ints[1];
    l = (int)ints[2];
    adapt = ints[3] != 0;
    saturation.code = (int)ints[4];
    barrier.present = ints[5] != 0;
    composite = ints[6] != 0;
    const int knots = (int)ints[7];
    if (knots < 0) throw std::runtime_error("SP-ID description: a negative number of knots");
    if (saturation.code != TANH && saturation.code != LINEAR_SATURATION)
      throw std::runtime_error("SP-ID description: unknown saturation code");
    position_function = (TwoArgument)(uintptr_t)pointers[0];
    jacobian_function = (TwoArgument)(uintptr_t)pointers[1];
    regressor_function = (TwoArgument)(uintptr_t)pointers[2];
    jacobian_dot_function = (FourArgument)(uintptr_t)pointers[3];
    position_regressor_function = (OneArgument)(uintptr_t)pointers[4];
    const layout::SPIDFloats field(n, m, l, knots);
    const Floats floats(data, count, field.size, "controller description");
    saturation.gamma = floats.scalar(field.saturation_gamma);
    saturation.knee = floats.scalar(field.saturation_knee);
    k_p = floats.scalar(field.k_p);
    alpha = floats.scalar(field.alpha);
    K_v = floats.vector(field.K_v);
    K_I = floats.vector(field.K_I);
    Lambda = floats.vector(field.Lambda);
    K_D = floats.vector(field.K_D);
    L_1 = floats.vector(field.L_1);
    L_2 = floats.vector(field.L_2);
    L_L = floats.vector(field.L_L);
    L_R = floats.vector(field.L_R);
    L_E = floats.vector(field.L_E);
    L_N = floats.vector(field.L_N);
    Gamma = floats.vector(field.Gamma);
    bounds.theta_J_min = floats.vector(field.theta_J_min);
    bounds.theta_J_max = floats.vector(field.theta_J_max);
    bounds.theta_K_min = floats.scalar(field.theta_K_min);
    target = floats.vector(field.target);
    if (barrier.present) {
      barrier.upper_edge = floats.vector(field.barrier_upper_edge);
      barrier.lower_edge = floats.vector(field.barrier_lower_edge);
      barrier.inverse_width = floats.vector(field.barrier_inverse_width);
      barrier.strength = floats.vector(field.barrier_strength);
    }
    path.read(floats, field, knots, n, m, position_function, jacobian_function);
    shaping.read(floats, field, n, m);
    const int clock = path.present ? 1 : 0;
    at_v = 0;
    at_z = n;
    at_J = 2 * n;
    at_K = 2 * n + l;
    at_tau = 3 * n + l;  // only with a path
    at_L = 3 * n + l + clock;
    at_R = 4 * n + l + clock;
    at_E = 5 * n + l + clock;
    at_N = 6 * n + l + clock;
    size = 7 * n + l + clock;
    theta_J.resize(l);
    theta_K.resize(n);
    e.resize(m);
    s.resize(m);
    s_prime.resize(m);
    J.resize(m * n);
    JTs.resize(n);
    Y.resize(m * l);
    J_dot.resize(m * n);
    w.resize(n);
    w_dot.resize(n);
    minus_inverse_K.resize(n);
    curvature.resize(n);
    Jqd.resize(m);
    gradient.resize(n);
    believed.resize(m);
    Y_h.resize(m * l);
    weighted_error.resize(m);
    null_space.resize(n);
    JTs_plain.resize(n);
  }

  /* SPIDController.step, eqs. (9)-(15) and (36)-(40) */
  void step(const double *X, const double *q, const double *qd, const double *I,
            const double *x, double *u, double *derivative, double *I_d,
            double *I_d_dot_out) override {
    // the estimates the law uses: the projection of the state onto the bounds (14)-(15)
    bounds.clip_estimates(l, n, x + at_J, x + at_K, theta_J.data(), theta_K.data());
    // e = X − X_r(τ); X_r = X_d without a path
    const double *X_r = target.data();
    if (path.present) {
      path.evaluate(x[at_tau], target.data());
      X_r = path.X_r.data();
    }
    for (int i = 0; i < m; ++i) e[i] = X[i] - X_r[i];
    saturation.apply(m, e.data(), s.data(), s_prime.data());
    jacobian_function(q, theta_J.data(), J.data());  // Ĵ (m, n)
    for (int j = 0; j < n; ++j) {  // Ĵᵀ s(e)
      double sum = 0.0;
      for (int i = 0; i < m; ++i) sum += s[i] * J[i * n + j];
      JTs[j] = sum;
    }
    // the barrier inside its zones: p = Ĵᵀ s(e) + ∇𝓑(q)
    if (shaping.present) std::copy(JTs.begin(), JTs.end(), JTs_plain.begin());
    bool barrier_active = barrier.active(n, q);
    if (barrier_active) {
      barrier.terms(n, q, gradient.data(), curvature.data());
      for (int i = 0; i < n; ++i) JTs[i] = JTs[i] + gradient[i];
    }
    double *v_dot = derivative + at_v;
    double *y = derivative + at_z;  // ż = y (9)
    for (int i = 0; i < n; ++i) y[i] = JTs[i] * alpha + qd[i];  // (11)
    if (path.present) {  // y − φ q̇_p + α k_N c (I − Ĵ⁺Ĵ)(q − q_p)
      if (path.feed_forward)
        for (int i = 0; i < n; ++i) y[i] = y[i] - path.q_p_dot[i];
      if (path.null_space_active()) {
        path.null_space(J.data(), q, null_space.data());
        const double scale = alpha * path.null_space_gain * path.c;
        for (int i = 0; i < n; ++i) y[i] = y[i] + scale * null_space[i];
      }
    }
    if (shaping.present)  // + α p_S (velocity_shaping.hpp)
      shaping.add(J.data(), s.data(), q, barrier, alpha, JTs_plain.data(), y);
    for (int i = 0; i < n; ++i) v_dot[i] = y[i] - Lambda[i] * x[at_v + i];  // (10)
    double *theta_J_dot = derivative + at_J;
    double *theta_K_dot = derivative + at_K;
    if (adapt) {
      regressor_function(q, qd, Y.data());  // Y_J (m, l)
      if (composite) {  // Γ ε, ε = h(q, θ̂_J) − X, and Y_h(q) of the composite term
        position_function(q, theta_J.data(), believed.data());
        for (int i = 0; i < m; ++i) weighted_error[i] = Gamma[i] * (believed[i] - X[i]);
        position_regressor_function(q, Y_h.data());
      }
      for (int k = 0; k < l; ++k) {  // L₁ [Y_Jᵀ s(e) − Y_hᵀ Γ ε] (12 + composite)
        double sum = 0.0;
        for (int i = 0; i < m; ++i) sum += s[i] * Y[i * l + k];
        if (composite) {
          double correction = 0.0;
          for (int i = 0; i < m; ++i) correction += weighted_error[i] * Y_h[i * l + k];
          sum -= correction;
        }
        theta_J_dot[k] = L_1[k] * sum;
      }
      for (int i = 0; i < n; ++i) theta_K_dot[i] = (-L_2[i] * qd[i]) * JTs[i];  // (13)
      bounds.project_rates(l, n, theta_J.data(), theta_K.data(), theta_J_dot, theta_K_dot);
    } else {
      for (int k = at_J; k < size; ++k) derivative[k] = 0.0;
    }
    if (path.present) derivative[at_tau] = 1.0;  // τ̇ = 1
    // w = Ĵᵀ k_p s(e) + K_v v + K_I z,  I_d = −w / θ̂_K  (9)
    for (int i = 0; i < n; ++i) {
      w[i] = K_v[i] * x[at_v + i] + K_I[i] * x[at_z + i];
      w[i] += k_p * JTs[i];
      minus_inverse_K[i] = -1.0 / theta_K[i];
      I_d[i] = w[i] * minus_inverse_K[i];
    }
    // ẇ = (dĴ/dt)ᵀ k_p s + Ĵᵀ k_p (s' ⊙ ê̇) + K_v v̇ + K_I y,  ê̇ = Ĵ q̇ − Ẋ_r
    jacobian_dot_function(q, qd, theta_J.data(), theta_J_dot, J_dot.data());
    for (int i = 0; i < m; ++i) {
      double sum = 0.0;
      for (int j = 0; j < n; ++j) sum += J[i * n + j] * qd[j];
      if (path.present) sum = sum - path.X_r_dot[i];
      Jqd[i] = s_prime[i] * sum;
    }
    for (int j = 0; j < n; ++j) {
      double first = 0.0, second = 0.0;
      for (int i = 0; i < m; ++i) first += s[i] * J_dot[i * n + j];
      for (int i = 0; i < m; ++i) second += Jqd[i] * J[i * n + j];
      double value = first + second;
      if (barrier_active) value += curvature[j] * qd[j];  // d/dt ∇𝓑 = diag(∇²𝓑) q̇
      value *= k_p;
      value += K_v[j] * v_dot[j] + K_I[j] * y[j];
      w_dot[j] = value;
    }
    // İ_d = −(ẇ + I_d θ̂̇_K)/θ̂_K,  Ĩ = I − I_d,
    // u = L̂ İ_d + R̂ I_d + K̂_E q̇ − diag(y) θ̂_K'N − K_D Ĩ  (36), rates (37)-(40)
    for (int i = 0; i < n; ++i) {
      double I_d_dot = adapt ? (I_d[i] * theta_K_dot[i] + w_dot[i]) * minus_inverse_K[i]
                             : w_dot[i] * minus_inverse_K[i];
      if (I_d_dot_out) I_d_dot_out[i] = I_d_dot;
      double I_tilde = I[i] - I_d[i];
      double voltage = x[at_L + i] * I_d_dot + x[at_R + i] * I_d[i];
      voltage = voltage + x[at_E + i] * qd[i];
      voltage = voltage - x[at_N + i] * y[i];
      u[i] = voltage - K_D[i] * I_tilde;
      if (adapt) {
        derivative[at_L + i] = (I_d_dot * I_tilde) * -L_L[i];
        derivative[at_R + i] = (I_d[i] * I_tilde) * -L_R[i];
        derivative[at_E + i] = (qd[i] * I_tilde) * -L_E[i];
        derivative[at_N + i] = (y[i] * I_tilde) * L_N[i];
      }
    }
  }

  /* SPIDController.advance: forward Euler, then the projection of the update */
  void advance(double *x, const double *derivative, double dt) override {
    for (int k = 0; k < size; ++k) x[k] = x[k] + dt * derivative[k];
    bounds.clip_update(l, n, x + at_J, x + at_K);
  }
};

}  // namespace rled
