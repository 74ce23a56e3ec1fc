/* The RLED plant (4)-(5) (rled_control/plant/rled_plant.py, RLEDPlant.derivative): the arm's
 * ABA under the motors' torque, the damping and the stops, the armature circuits, and the
 * voltage limit (Actuators.clip_voltage). */
#pragma once

#include "arm.hpp"
#include "stops.hpp"

namespace rled {

struct Plant {
  int n;
  std::vector<double> torque_constant, resistance, back_emf, inverse_inductance;
  bool diagonal_damping;
  std::vector<double> damping;  // (n, n) row-major
  Stops stops;
  bool limited;
  std::vector<double> voltage_limit;
  std::vector<double> tau, scratch;

  /* floats: layout::PlantFloats (rled_control.compiled.packing.PLANT_FLOATS) */
  Plant(int joints, int axes, const double *data, std::ptrdiff_t count) : n(joints) {
    const layout::PlantFloats field(n, axes, 0);
    const Floats floats(data, count, field.size, "plant description");
    torque_constant = floats.vector(field.torque_constant);
    resistance = floats.vector(field.resistance);
    back_emf = floats.vector(field.back_emf);
    inverse_inductance = floats.vector(field.inverse_inductance);
    diagonal_damping = floats.flag(field.damping_is_diagonal);
    damping = floats.vector(field.damping);
    stops = Stops(floats, field);
    limited = floats.flag(field.voltage_limited);
    if (limited) voltage_limit = floats.vector(field.voltage_limit);
    tau.resize(n);
    scratch.resize(n);
  }

  /* Actuators.clip_voltage: np.clip(u, -limit, limit) */
  void clip(double *u) const {
    if (!limited) return;
    for (int i = 0; i < n; ++i) {
      double low = -voltage_limit[i], high = voltage_limit[i];
      double value = u[i];
      if (value < low) value = low;
      if (value > high) value = high;
      u[i] = value;
    }
  }

  /* RLEDPlant.derivative: (q̇, ABA(q, q̇, K_N I − B q̇ + τ_stop), L⁻¹(u − R I − K_E q̇)) */
  void derivative(Arm &arm, const double *x, const double *u, double *dx) {
    const double *q = x, *qd = x + n, *current = x + 2 * n;
    for (int i = 0; i < n; ++i) dx[i] = qd[i];
    for (int i = 0; i < n; ++i) tau[i] = torque_constant[i] * current[i];
    if (diagonal_damping) {
      for (int i = 0; i < n; ++i) scratch[i] = damping[i * n + i] * qd[i];
    } else {
      for (int i = 0; i < n; ++i) {
        double sum = 0.0;
        for (int j = 0; j < n; ++j) sum += damping[i * n + j] * qd[j];
        scratch[i] = sum;
      }
    }
    for (int i = 0; i < n; ++i) tau[i] -= scratch[i];
    stops.add_torque(n, q, qd, tau.data());
    arm.acceleration(q, qd, tau.data(), dx + n);
    for (int i = 0; i < n; ++i) {
      double rate = resistance[i] * current[i] + back_emf[i] * qd[i];
      dx[2 * n + i] = (u[i] - rate) * inverse_inductance[i];
    }
  }
};

}  // namespace rled
