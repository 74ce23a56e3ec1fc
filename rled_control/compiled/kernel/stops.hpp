/* The joints' hard stops (rled_control/plant/joint_stops.py, JointStops.torque): a spring and
 * a damper that push back only past a limit. */
#pragma once

#include "common.hpp"

namespace rled {

struct Stops {
  bool present = false;
  std::vector<double> lower, upper, stiffness, damping;

  Stops() {}
  /* the stop fields of layout::PlantFloats */
  Stops(const Floats &floats, const layout::PlantFloats &field) {
    present = floats.flag(field.stops_present);
    if (present) {
      lower = floats.vector(field.stop_lower);
      upper = floats.vector(field.stop_upper);
      stiffness = floats.vector(field.stop_stiffness);
      damping = floats.vector(field.stop_damping);
    }
  }

  /* JointStops.torque added to tau: only past a limit */
  void add_torque(int n, const double *q, const double *qd, double *tau) const {
    if (!present) return;
    for (int i = 0; i < n; ++i) {
      bool above = q[i] > upper[i], below = q[i] < lower[i];
      if (!(above || below)) continue;
      double outward = above ? 1.0 : -1.0;
      double depth = above ? q[i] - upper[i] : lower[i] - q[i];
      double rate = outward * qd[i];
      double force = stiffness[i] * depth + damping[i] * rate;
      if (!(force > 0.0)) force = force != force ? force : 0.0;  // np.maximum keeps NaN
      tau[i] += -outward * force;
    }
  }
};

}  // namespace rled
