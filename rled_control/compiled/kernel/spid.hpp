/* The SP-ID law (rled_control/controllers/spid/law.py, SPIDController.step and .advance):
 * the task-space PID with its filtered velocity (9)-(11), the kinematic and torque-constant
 * adaptation (12)-(15) with the composite term, the desired current's rate, and the voltage
 * law (36) with the actuator adaptation (37)-(40). The saturation, the barrier and the
 * projections are their own parts (saturation.hpp, barrier.hpp, projection.hpp). */
#pragma once

#include "barrier.hpp"
#include "controller.hpp"
#include "projection.hpp"
#include "saturation.hpp"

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
  /* layout of the state (SPIDState) */
  int at_v, at_z, at_J, at_K, at_L, at_R, at_E, at_N;
  /* scratch */
  std::vector<double> theta_J, theta_K, e, s, s_prime, J, JTs, Y, J_dot, w, w_dot, minus_inverse_K,
      curvature, Jqd, gradient, believed, Y_h, weighted_error;

  /* ints: n, m, l, adapt, saturation code, barrier flag, composite flag; pointers: position,
   * jacobian, regressor, jacobian_dot, position_regressor. floats: layout::SPIDFloats
   * (rled_control.compiled.packing.SPID_FLOATS). */
  SPID(const long long *ints, std::ptrdiff_t int_count, const long long *pointers,
       const double *data, std::ptrdiff_t count) {
    if (int_count != 7) throw std::runtime_error("SP-ID description: 7 integers expected");
    n = (int)ints[0];
    m = (int)ints[1];
    l = (int)ints[2];
    adapt = ints[3] != 0;
    saturation.code = (int)ints[4];
    barrier.present = ints[5] != 0;
    composite = ints[6] != 0;
    if (saturation.code != TANH && saturation.code != LINEAR_SATURATION)
      throw std::runtime_error("SP-ID description: unknown saturation code");
    position_function = (TwoArgument)(uintptr_t)pointers[0];
    jacobian_function = (TwoArgument)(uintptr_t)pointers[1];
    regressor_function = (TwoArgument)(uintptr_t)pointers[2];
    jacobian_dot_function = (FourArgument)(uintptr_t)pointers[3];
    position_regressor_function = (OneArgument)(uintptr_t)pointers[4];
    const layout::SPIDFloats field(n, m, l);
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
    at_v = 0;
    at_z = n;
    at_J = 2 * n;
    at_K = 2 * n + l;
    at_L = 3 * n + l;
    at_R = 4 * n + l;
    at_E = 5 * n + l;
    at_N = 6 * n + l;
    size = 7 * n + l;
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
  }

  /* SPIDController.step, eqs. (9)-(15) and (36)-(40) */
  void step(const double *X, const double *q, const double *qd, const double *I,
            const double *x, double *u, double *derivative, double *I_d,
            double *I_d_dot_out) override {
    // the estimates the law uses: the projection of the state onto the bounds (14)-(15)
    bounds.clip_estimates(l, n, x + at_J, x + at_K, theta_J.data(), theta_K.data());
    for (int i = 0; i < m; ++i) e[i] = X[i] - target[i];
    saturation.apply(m, e.data(), s.data(), s_prime.data());
    jacobian_function(q, theta_J.data(), J.data());  // Ĵ (m, n)
    for (int j = 0; j < n; ++j) {  // Ĵᵀ s(e)
      double sum = 0.0;
      for (int i = 0; i < m; ++i) sum += s[i] * J[i * n + j];
      JTs[j] = sum;
    }
    // the barrier inside its zones: p = Ĵᵀ s(e) + ∇𝓑(q)
    bool barrier_active = barrier.active(n, q);
    if (barrier_active) {
      barrier.terms(n, q, gradient.data(), curvature.data());
      for (int i = 0; i < n; ++i) JTs[i] = JTs[i] + gradient[i];
    }
    double *v_dot = derivative + at_v;
    double *y = derivative + at_z;  // ż = y (9)
    for (int i = 0; i < n; ++i) {
      y[i] = JTs[i] * alpha + qd[i];                   // (11)
      v_dot[i] = y[i] - Lambda[i] * x[at_v + i];       // (10)
    }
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
    // w = Ĵᵀ k_p s(e) + K_v v + K_I z,  I_d = −w / θ̂_K  (9)
    for (int i = 0; i < n; ++i) {
      w[i] = K_v[i] * x[at_v + i] + K_I[i] * x[at_z + i];
      w[i] += k_p * JTs[i];
      minus_inverse_K[i] = -1.0 / theta_K[i];
      I_d[i] = w[i] * minus_inverse_K[i];
    }
    // ẇ = (dĴ/dt)ᵀ k_p s + Ĵᵀ k_p (s' ⊙ Ĵ q̇) + K_v v̇ + K_I y
    jacobian_dot_function(q, qd, theta_J.data(), theta_J_dot, J_dot.data());
    for (int i = 0; i < m; ++i) {
      double sum = 0.0;
      for (int j = 0; j < n; ++j) sum += J[i * n + j] * qd[j];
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
