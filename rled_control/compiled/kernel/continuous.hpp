/* The continuous mode's loop between output samples (rled_control/simulation/continuous.py,
 * run_continuous), in the kernel: Bdf steps with, after each, the same checks in the same
 * order as the Python loop — the state's bounds, the evaluation budget, the wall-time budget —
 * then the output samples the step passed (dense output), then the crawl test that lets Python
 * restart at a projection bound. A stretch ends at t_stop (the next progress point) or after
 * max_steps steps, so that Python shows progress and a KeyboardInterrupt arrives between
 * stretches (rled_control/compiled/integrate.py drives it). */
#pragma once

#include "bdf.hpp"

#include <chrono>
#include <cstring>

namespace rled {

/* How a stretch ended (CompiledIntegrator in rled_control/compiled/integrate.py) */
enum IntegratorStatus {
  STRETCH_DONE = 0,   // t_stop reached or max_steps taken: call again
  HORIZON = 1,        // t reached the horizon; every output row is written
  NON_FINITE = 2,     // a non-finite derivative (Bdf::bad_t, bad_x)
  STEP_FAILED = 3,    // the step size fell below the spacing of the numbers at t
  OUT_OF_BOUNDS = 4,  // the state after the step is out of bounds (Loop::within_bounds)
  OVER_BUDGET = 5,    // evaluations above base + per_second * t
  OVER_WALL = 6,      // wall time of this stretch above wall_seconds
  CRAWLING = 7,       // the last step was shorter than crawl_step
};

struct Stretch {
  const double *times;  // the output times (rows)
  double *states;       // (rows, size) output rows
  long long rows, index;
  double t_stop;
  long long max_steps;
  double max_state, max_joint_velocity;
  double budget_base, per_second;  // the evaluation budget
  double wall_seconds;             // < 0: none
  double crawl_step;
};

/* the dense output's rows at times[index..] <= t; the row at exactly t is the step's end */
inline void store_outputs(const Bdf &bdf, Stretch &s) {
  int size = bdf.N;
  while (s.index < s.rows && s.times[s.index] <= bdf.t) {
    double *row = s.states + s.index * size;
    if (s.times[s.index] == bdf.t)
      std::memcpy(row, bdf.y.data(), sizeof(double) * size);
    else
      bdf.dense(s.times[s.index], row);
    ++s.index;
  }
}

inline int advance(Bdf &bdf, Stretch &s) {
  auto started = std::chrono::steady_clock::now();
  Loop &loop = bdf.loop;
  for (long long k = 0; k < s.max_steps; ++k) {
    if (bdf.finished()) return HORIZON;
    try {
      if (!bdf.step()) return STEP_FAILED;
    } catch (const NonFiniteDerivative &) {
      return NON_FINITE;
    }
    const double *y = bdf.y.data();
    if (!loop.within_bounds(y, y + loop.plant_size, s.max_state, s.max_joint_velocity))
      return OUT_OF_BOUNDS;
    if ((double)bdf.evaluations > s.budget_base + s.per_second * bdf.t) return OVER_BUDGET;
    if (s.wall_seconds >= 0.0) {
      std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - started;
      if (elapsed.count() > s.wall_seconds) return OVER_WALL;
    }
    store_outputs(bdf, s);
    if (bdf.finished()) {  // the solver stops at the horizon: the rows left are its state
      for (; s.index < s.rows; ++s.index)
        std::memcpy(s.states + s.index * bdf.N, y, sizeof(double) * bdf.N);
      return HORIZON;
    }
    if (bdf.step_size() < s.crawl_step) return CRAWLING;
    if (bdf.t >= s.t_stop) return STRETCH_DONE;
  }
  return STRETCH_DONE;
}

}  // namespace rled
