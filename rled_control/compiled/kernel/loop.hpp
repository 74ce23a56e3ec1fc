/* The closed loop of one run (rled_control/simulation/run.py): the continuous-time
 * right-hand side, the recorded outputs of a state, the sampled-data loop's RK4 substep of the
 * plant with u held, and the divergence check. The loop over samples is sampled() in
 * closed_loop.cpp. */
#pragma once

#include "plant.hpp"
#include "spid.hpp"

namespace rled {

enum SampledStatus { CONTINUE = 0, FINISHED = 1, DIVERGED = 2 };

struct Loop {
  Arm arm;
  Plant plant;
  std::unique_ptr<ControllerKernel> controller;
  int n, m, plant_size, size;
  std::vector<double> X, u, I_d, controller_derivative, seen_X, seen_qd;
  std::vector<double> k1, k2, k3, k4, trial;

  Loop(const long long *arm_ints, std::ptrdiff_t arm_int_count, const double *arm_floats,
       std::ptrdiff_t arm_float_count, const double *plant_floats,
       std::ptrdiff_t plant_float_count, int controller_code, const long long *controller_ints,
       std::ptrdiff_t controller_int_count, const long long *pointers,
       const double *controller_floats, std::ptrdiff_t controller_float_count)
      : arm(arm_ints, arm_int_count, arm_floats, arm_float_count),
        plant(arm.n, arm.m, plant_floats, plant_float_count) {
    if (controller_code != SPID_CODE) throw std::runtime_error("unknown controller code");
    controller.reset(new SPID(controller_ints, controller_int_count, pointers, controller_floats,
                              controller_float_count));
    n = arm.n;
    m = arm.m;
    plant_size = 3 * n;
    size = plant_size + controller->size;
    X.resize(m);
    seen_X.resize(m);
    seen_qd.resize(n);
    u.resize(n);
    I_d.resize(n);
    controller_derivative.resize(controller->size);
    for (auto *buffer : {&k1, &k2, &k3, &k4, &trial}) buffer->resize(plant_size);
  }

  /* the closed loop's right-hand side (simulation._run_continuous.rhs); false when the
   * derivative has a non-finite entry or sum */
  bool rhs(const double *x, double *dx) {
    const double *q = x, *qd = x + n, *current = x + 2 * n;
    arm.position(q, X.data());
    controller->step(X.data(), q, qd, current, x + plant_size, u.data(), dx + plant_size,
                     I_d.data(), nullptr);
    plant.clip(u.data());
    plant.derivative(arm, x, u.data(), dx);
    double sum = 0.0;
    for (int i = 0; i < size; ++i) sum += dx[i];
    return std::isfinite(sum);
  }

  /* the recorded outputs of a state: X, I_d and the applied (clipped) u */
  void outputs(const double *x, double *X_out, double *I_d_out, double *u_out) {
    const double *q = x, *qd = x + n, *current = x + 2 * n;
    arm.position(q, X_out);
    controller->step(X_out, q, qd, current, x + plant_size, u_out,
                     controller_derivative.data(), I_d_out, nullptr);
    plant.clip(u_out);
  }

  /* simulation._rk4: one classical Runge-Kutta step of the plant with u held, in place */
  void rk4(double *xp, const double *voltage, double h) {
    double half = 0.5 * h;
    plant.derivative(arm, xp, voltage, k1.data());
    for (int i = 0; i < plant_size; ++i) trial[i] = xp[i] + half * k1[i];
    plant.derivative(arm, trial.data(), voltage, k2.data());
    for (int i = 0; i < plant_size; ++i) trial[i] = xp[i] + half * k2[i];
    plant.derivative(arm, trial.data(), voltage, k3.data());
    for (int i = 0; i < plant_size; ++i) trial[i] = xp[i] + h * k3[i];
    plant.derivative(arm, trial.data(), voltage, k4.data());
    double sixth = h / 6.0;
    for (int i = 0; i < plant_size; ++i) {
      double sum = (k2[i] + k3[i]) * 2.0;
      sum = k1[i] + sum;
      sum = sum + k4[i];
      xp[i] = sum * sixth + xp[i];
    }
  }

  /* simulation._check: false when the state has a non-finite entry, one beyond max_state or
   * a joint velocity beyond max_joint_velocity */
  bool within_bounds(const double *xp, const double *xc, double max_state,
                     double max_joint_velocity) const {
    double peak = 0.0;
    bool finite = true;
    for (int i = 0; i < plant_size; ++i) {
      double value = std::fabs(xp[i]);
      if (!std::isfinite(value)) finite = false;
      if (value > peak) peak = value;
    }
    for (int i = 0; i < controller->size; ++i) {
      double value = std::fabs(xc[i]);
      if (!std::isfinite(value)) finite = false;
      if (value > peak) peak = value;
    }
    if (!finite || peak > max_state) return false;
    for (int i = 0; i < n; ++i)
      if (std::fabs(xp[n + i]) > max_joint_velocity) return false;
    return true;
  }
};

}  // namespace rled
