/* A controller in the kernel: its step and its digital update on raw arrays. SP-ID
 * (spid.hpp) is the one there is; another controller adds a subclass, a code here and in
 * rled_control.compiled.describe, and its float layout in rled_control.compiled.packing. */
#pragma once

#include "common.hpp"

namespace rled {

/* Controller kind codes of rled_control.compiled.describe. */
enum ControllerCode { SPID_CODE = 0 };

struct ControllerKernel {
  int size = 0;  // state size
  virtual ~ControllerKernel() {}
  /* u (before the voltage limit), ξ̇, I_d and (when not null) İ_d from X, q, q̇, I, ξ */
  virtual void step(const double *X, const double *q, const double *qd, const double *I,
                    const double *state, double *u, double *state_derivative, double *I_d,
                    double *I_d_dot) = 0;
  /* the digital controller's update ξ ← Π(ξ + Δt ξ̇) (Controller.advance), in place */
  virtual void advance(double *state, const double *state_derivative, double dt) = 0;
};

}  // namespace rled
