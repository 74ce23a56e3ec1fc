/* The RLED closed loop in compiled code: the plant (4)-(5), the SP-ID law (9)-(15), (36)-(40),
 * the continuous-time right-hand side and the sampled-data loop of rled_control.simulation.run.
 *
 * Written by hand, compiled once per machine by rled_control.compiled.build (g++, against the
 * Pinocchio headers and library of the `pin` wheel) and loaded as the CPython extension
 * module `rled_closed_loop`. Every formula follows the Python code it stands for, operation
 * by operation, so that the two paths give the same trajectories to round-off:
 *
 *   plant derivative    rled_control/plant.py          RLEDPlant.derivative
 *   measurement         rled_control/plant.py          RLEDPlant.measure (Pinocchio FK)
 *   hard stops          rled_control/joint_stops.py    JointStops.torque
 *   SP-ID step          rled_control/controllers/spid.py  SPIDController.step / advance
 *   barrier             rled_control/limit_avoidance.py  LimitAvoidance.terms
 *   saturations         rled_control/saturation.py     Tanh, LinearSaturation
 *   sampled loop, RK4   rled_control/simulation.py     _run_sampled, _rk4
 *
 * Pinocchio stays the source of the rigid-body dynamics (pinocchio::aba and
 * pinocchio::forwardKinematics of libpinocchio_default, on a Model rebuilt joint by joint
 * from the arm's own pin.Model) and the generated regressor the source of the kinematics
 * (its compiled C functions, called through the addresses its extension module reports).
 *
 * A controller is a ControllerKernel (step and advance on raw arrays); SP-ID is the one here.
 * Another controller adds a subclass and a kind code; rled_control.compiled.describe says
 * which controllers have one.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace rled {

typedef Eigen::Ref<const Eigen::VectorXd> ConstRef;
/* the regressor's generated functions (rled_control/kinematics/codegen.py) */
typedef void (*OneArgument)(const double *, double *);
typedef void (*TwoArgument)(const double *, const double *, double *);
typedef void (*FourArgument)(const double *, const double *, const double *, const double *,
                             double *);

/* ------------------------------------------------------------------------ reading arrays */
struct Reader {
  const double *data;
  Py_ssize_t size;
  Py_ssize_t at = 0;
  Reader(const double *d, Py_ssize_t s) : data(d), size(s) {}
  double take() {
    if (at >= size) throw std::runtime_error("parameter array too short");
    return data[at++];
  }
  std::vector<double> vector(Py_ssize_t count) {
    std::vector<double> out(count);
    for (Py_ssize_t i = 0; i < count; ++i) out[i] = take();
    return out;
  }
  void finish(const char *what) {
    if (at != size) throw std::runtime_error(std::string(what) + ": parameter array too long");
  }
};

/* ------------------------------------------------------------------------ the true arm */
/* Joint type codes, as rled_control.compiled.describe.JOINT_CODES writes them. */
enum JointCode {
  RX = 0, RY, RZ, REVOLUTE_UNALIGNED, PX, PY, PZ, PRISMATIC_UNALIGNED, RUBX, RUBY, RUBZ,
  REVOLUTE_UNBOUNDED_UNALIGNED
};

struct Arm {
  pinocchio::Model model;
  std::unique_ptr<pinocchio::Data> data;
  int n = 0;
  int m = 0;
  pinocchio::JointIndex tip_parent = 0;
  pinocchio::SE3 tip_placement;
  std::vector<int> axes;
  std::vector<int> idx_q, idx_v, nq;  // per joint
  Eigen::VectorXd q_pin, v, tau;

  /* ints: n, m, tip_parent, axes[m], then per joint: code, parent, idx_q, idx_v, nq.
   * floats: gravity (3); per joint: rotation (9, row-major), translation (3), axis (3),
   * mass, lever (3), rotational inertia at the centre of mass (9, row-major), armature;
   * the tip frame's placement in its parent joint: rotation (9), translation (3). */
  Arm(const long long *ints, Py_ssize_t int_count, Reader &floats) {
    Py_ssize_t at = 0;
    auto next = [&]() -> long long {
      if (at >= int_count) throw std::runtime_error("arm description: integer array too short");
      return ints[at++];
    };
    n = (int)next();
    m = (int)next();
    tip_parent = (pinocchio::JointIndex)next();
    for (int i = 0; i < m; ++i) axes.push_back((int)next());
    Eigen::Vector3d gravity;
    for (int i = 0; i < 3; ++i) gravity[i] = floats.take();
    for (int j = 0; j < n; ++j) {
      int code = (int)next();
      pinocchio::JointIndex parent = (pinocchio::JointIndex)next();
      idx_q.push_back((int)next());
      idx_v.push_back((int)next());
      nq.push_back((int)next());
      Eigen::Matrix3d rotation;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) rotation(r, c) = floats.take();
      Eigen::Vector3d translation, axis, lever;
      for (int i = 0; i < 3; ++i) translation[i] = floats.take();
      for (int i = 0; i < 3; ++i) axis[i] = floats.take();
      double mass = floats.take();
      for (int i = 0; i < 3; ++i) lever[i] = floats.take();
      Eigen::Matrix3d inertia;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) inertia(r, c) = floats.take();
      double armature = floats.take();
      pinocchio::SE3 placement(rotation, translation);
      std::string name = "joint" + std::to_string(j + 1);
      pinocchio::JointIndex id;
      switch (code) {
        case RX: id = model.addJoint(parent, pinocchio::JointModelRX(), placement, name); break;
        case RY: id = model.addJoint(parent, pinocchio::JointModelRY(), placement, name); break;
        case RZ: id = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name); break;
        case REVOLUTE_UNALIGNED:
          id = model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(axis), placement,
                              name);
          break;
        case PX: id = model.addJoint(parent, pinocchio::JointModelPX(), placement, name); break;
        case PY: id = model.addJoint(parent, pinocchio::JointModelPY(), placement, name); break;
        case PZ: id = model.addJoint(parent, pinocchio::JointModelPZ(), placement, name); break;
        case PRISMATIC_UNALIGNED:
          id = model.addJoint(parent, pinocchio::JointModelPrismaticUnaligned(axis), placement,
                              name);
          break;
        case RUBX:
          id = model.addJoint(parent, pinocchio::JointModelRUBX(), placement, name);
          break;
        case RUBY:
          id = model.addJoint(parent, pinocchio::JointModelRUBY(), placement, name);
          break;
        case RUBZ:
          id = model.addJoint(parent, pinocchio::JointModelRUBZ(), placement, name);
          break;
        case REVOLUTE_UNBOUNDED_UNALIGNED:
          id = model.addJoint(parent, pinocchio::JointModelRevoluteUnboundedUnaligned(axis),
                              placement, name);
          break;
        default: throw std::runtime_error("arm description: unknown joint code");
      }
      /* set, not appended: appendBodyToJoint would recombine the centre of mass */
      model.inertias[id] = pinocchio::Inertia(mass, lever, pinocchio::Symmetric3(inertia));
      model.armature[model.joints[id].idx_v()] = armature;
    }
    Eigen::Matrix3d tip_rotation;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) tip_rotation(r, c) = floats.take();
    Eigen::Vector3d tip_translation;
    for (int i = 0; i < 3; ++i) tip_translation[i] = floats.take();
    tip_placement = pinocchio::SE3(tip_rotation, tip_translation);
    model.gravity = pinocchio::Motion(gravity, Eigen::Vector3d::Zero());
    if (at != int_count) throw std::runtime_error("arm description: integer array too long");
    if (model.nv != n) throw std::runtime_error("arm description: nv differs from n");
    data.reset(new pinocchio::Data(model));
    q_pin.resize(model.nq);
    v.resize(n);
    tau.resize(n);
  }

  /* ArmModel.to_pinocchio: cos/sin for a continuous joint */
  void configuration(const double *q) {
    for (int j = 0; j < n; ++j) {
      if (nq[j] == 2) {
        q_pin[idx_q[j]] = std::cos(q[idx_v[j]]);
        q_pin[idx_q[j] + 1] = std::sin(q[idx_v[j]]);
      } else {
        q_pin[idx_q[j]] = q[idx_v[j]];
      }
    }
  }

  /* X = h(q): the tip's position on the task axes (ArmModel.position) */
  void position(const double *q, double *X) {
    configuration(q);
    pinocchio::forwardKinematics(model, *data, ConstRef(q_pin));
    const pinocchio::SE3 tip = data->oMi[tip_parent] * tip_placement;
    for (int i = 0; i < m; ++i) X[i] = tip.translation()[axes[i]];
  }

  /* q̈ = ABA(q, q̇, τ) (ArmModel.acceleration) */
  void acceleration(const double *q, const double *qd, const double *torque, double *out) {
    configuration(q);
    for (int i = 0; i < n; ++i) {
      v[i] = qd[i];
      tau[i] = torque[i];
    }
    pinocchio::aba(model, *data, ConstRef(q_pin), ConstRef(v), ConstRef(tau),
                   pinocchio::Convention::LOCAL);
    for (int i = 0; i < n; ++i) out[i] = data->ddq[i];
  }
};

/* ------------------------------------------------------------------------ the plant */
struct Plant {
  int n;
  std::vector<double> torque_constant, resistance, back_emf, inverse_inductance;
  bool diagonal_damping;
  std::vector<double> damping;  // (n,) diagonal or (n, n) row-major
  bool stops;
  std::vector<double> stop_lower, stop_upper, stop_stiffness, stop_damping;
  bool limited;
  std::vector<double> voltage_limit;
  std::vector<double> tau, scratch;

  /* floats: K_N, R, K_E, 1/L (n each); diagonal flag; damping (n or n²); stops flag, then
   * lower, upper, stiffness, damping (n each) when set; voltage-limit flag, then the limit. */
  Plant(int joints, Reader &r) : n(joints) {
    torque_constant = r.vector(n);
    resistance = r.vector(n);
    back_emf = r.vector(n);
    inverse_inductance = r.vector(n);
    diagonal_damping = r.take() != 0.0;
    damping = r.vector(diagonal_damping ? n : n * n);
    stops = r.take() != 0.0;
    if (stops) {
      stop_lower = r.vector(n);
      stop_upper = r.vector(n);
      stop_stiffness = r.vector(n);
      stop_damping = r.vector(n);
    }
    limited = r.take() != 0.0;
    if (limited) voltage_limit = r.vector(n);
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
      for (int i = 0; i < n; ++i) scratch[i] = damping[i] * qd[i];
    } else {
      for (int i = 0; i < n; ++i) {
        double sum = 0.0;
        for (int j = 0; j < n; ++j) sum += damping[i * n + j] * qd[j];
        scratch[i] = sum;
      }
    }
    for (int i = 0; i < n; ++i) tau[i] -= scratch[i];
    if (stops) {  // JointStops.torque: only past a limit
      for (int i = 0; i < n; ++i) {
        bool above = q[i] > stop_upper[i], below = q[i] < stop_lower[i];
        if (!(above || below)) continue;
        double outward = above ? 1.0 : -1.0;
        double depth = above ? q[i] - stop_upper[i] : stop_lower[i] - q[i];
        double rate = outward * qd[i];
        double force = stop_stiffness[i] * depth + stop_damping[i] * rate;
        if (!(force > 0.0)) force = force != force ? force : 0.0;  // np.maximum keeps NaN
        tau[i] += -outward * force;
      }
    }
    arm.acceleration(q, qd, tau.data(), dx + n);
    for (int i = 0; i < n; ++i) {
      double rate = resistance[i] * current[i] + back_emf[i] * qd[i];
      dx[2 * n + i] = (u[i] - rate) * inverse_inductance[i];
    }
  }
};

/* ------------------------------------------------------------------------ controllers */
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

/* Saturation codes of rled_control.compiled.describe. */
enum SaturationCode { TANH = 0, LINEAR_SATURATION = 1 };

struct SPID : ControllerKernel {
  int n, m, l;
  TwoArgument jacobian_function, regressor_function, position_function;
  FourArgument jacobian_dot_function;
  OneArgument position_regressor_function;
  bool adapt;
  bool composite;  // the composite kinematic term −L₁ Y_hᵀ Γ ε of (12) (Γ > 0 somewhere)
  int saturation;
  double gamma, knee;
  double k_p, alpha;
  std::vector<double> K_v, K_I, Lambda, K_D, L_1, L_2, L_L, L_R, L_E, L_N;
  std::vector<double> theta_J_min, theta_J_max;
  double theta_K_min;
  std::vector<double> target;
  std::vector<double> Gamma;
  bool barrier;
  std::vector<double> upper_edge, lower_edge, inverse_width, strength;
  /* layout of the state (SPIDState) */
  int at_v, at_z, at_J, at_K, at_L, at_R, at_E, at_N;
  /* scratch */
  std::vector<double> theta_J, theta_K, e, s, s_prime, J, JTs, Y, J_dot, w, w_dot, minus_inverse_K,
      curvature, Jqd, gradient, believed, Y_h, weighted_error;

  /* ints: n, m, l, adapt, saturation code, barrier flag, composite flag; pointers: position,
   * jacobian, regressor, jacobian_dot, position_regressor. floats: gamma, knee (linear
   * saturation; 0 for tanh), k_p, alpha, K_v, K_I, Lambda, K_D (n), L_1 (l), L_2, L_L, L_R,
   * L_E, L_N (n), θ_J,min, θ_J,max (l), θ_K,min, X_d (m), Γ (m); with the barrier: upper
   * edge, lower edge, 1/width, strength (n each). */
  SPID(const long long *ints, Py_ssize_t int_count, const long long *pointers, Reader &r) {
    if (int_count != 7) throw std::runtime_error("SP-ID description: 7 integers expected");
    n = (int)ints[0];
    m = (int)ints[1];
    l = (int)ints[2];
    adapt = ints[3] != 0;
    saturation = (int)ints[4];
    barrier = ints[5] != 0;
    composite = ints[6] != 0;
    if (saturation != TANH && saturation != LINEAR_SATURATION)
      throw std::runtime_error("SP-ID description: unknown saturation code");
    position_function = (TwoArgument)(uintptr_t)pointers[0];
    jacobian_function = (TwoArgument)(uintptr_t)pointers[1];
    regressor_function = (TwoArgument)(uintptr_t)pointers[2];
    jacobian_dot_function = (FourArgument)(uintptr_t)pointers[3];
    position_regressor_function = (OneArgument)(uintptr_t)pointers[4];
    gamma = r.take();
    knee = r.take();
    k_p = r.take();
    alpha = r.take();
    K_v = r.vector(n);
    K_I = r.vector(n);
    Lambda = r.vector(n);
    K_D = r.vector(n);
    L_1 = r.vector(l);
    L_2 = r.vector(n);
    L_L = r.vector(n);
    L_R = r.vector(n);
    L_E = r.vector(n);
    L_N = r.vector(n);
    theta_J_min = r.vector(l);
    theta_J_max = r.vector(l);
    theta_K_min = r.take();
    target = r.vector(m);
    Gamma = r.vector(m);
    if (barrier) {
      upper_edge = r.vector(n);
      lower_edge = r.vector(n);
      inverse_width = r.vector(n);
      strength = r.vector(n);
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

  /* s(e) and s'(e) (rled_control.controllers.parts.saturation) */
  void saturate() {
    if (saturation == TANH) {
      for (int i = 0; i < m; ++i) {
        double t = std::tanh(e[i]);
        s[i] = t;
        s_prime[i] = 1.0 - t * t;
      }
      return;
    }
    double a = knee * gamma;
    double width = gamma - a;
    for (int i = 0; i < m; ++i) {
      double magnitude = std::fabs(e[i]);
      double r = magnitude < a ? magnitude : a;  // np.minimum
      if (std::isnan(magnitude)) r = magnitude;
      double d = magnitude - a;  // np.clip(·, 0, w)
      if (d < 0.0) d = 0.0;
      if (d > width) d = width;
      double sign = e[i] > 0.0 ? 1.0 : (e[i] < 0.0 ? -1.0 : (e[i] == 0.0 ? 0.0 : e[i]));
      s[i] = sign * (r + d - d * d / (2.0 * width));
      s_prime[i] = 1.0 - d / width;
    }
  }

  /* SPIDController.step, eqs. (9)-(15) and (36)-(40) */
  void step(const double *X, const double *q, const double *qd, const double *I,
            const double *x, double *u, double *derivative, double *I_d,
            double *I_d_dot_out) override {
    // the estimates the law uses: the projection of the state onto the bounds (14)-(15)
    for (int k = 0; k < l; ++k) {
      double value = x[at_J + k];
      if (value < theta_J_min[k]) value = theta_J_min[k];
      if (value > theta_J_max[k]) value = theta_J_max[k];
      theta_J[k] = value;
    }
    for (int i = 0; i < n; ++i) {
      double value = x[at_K + i];
      theta_K[i] = value < theta_K_min ? theta_K_min : value;
      if (std::isnan(value)) theta_K[i] = value;
    }
    for (int i = 0; i < m; ++i) e[i] = X[i] - target[i];
    saturate();
    jacobian_function(q, theta_J.data(), J.data());  // Ĵ (m, n)
    for (int j = 0; j < n; ++j) {  // Ĵᵀ s(e)
      double sum = 0.0;
      for (int i = 0; i < m; ++i) sum += s[i] * J[i * n + j];
      JTs[j] = sum;
    }
    bool barrier_active = false;
    if (barrier) {  // LimitAvoidance.inside_zone, terms: p = Ĵᵀ s(e) + ∇𝓑(q)
      for (int i = 0; i < n; ++i)
        if (q[i] > upper_edge[i] || q[i] < lower_edge[i]) barrier_active = true;
      if (barrier_active) {
        for (int i = 0; i < n; ++i) {
          double above = q[i] - upper_edge[i];
          above = (above > 0.0 ? above : (above != above ? above : 0.0)) * inverse_width[i];
          double below = lower_edge[i] - q[i];
          below = (below > 0.0 ? below : (below != below ? below : 0.0)) * inverse_width[i];
          gradient[i] = strength[i] * (above * above - below * below);
          curvature[i] = 2.0 * strength[i] * (above + below) * inverse_width[i];
          JTs[i] = JTs[i] + gradient[i];
        }
      }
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
      for (int k = 0; k < l; ++k) {  // Φ₁ (14)
        double rate = theta_J_dot[k];
        if ((theta_J[k] >= theta_J_max[k] && rate >= 0.0) ||
            (theta_J[k] <= theta_J_min[k] && rate <= 0.0))
          theta_J_dot[k] = 0.0;
      }
      for (int i = 0; i < n; ++i)  // Φ₂ (15)
        if (theta_K[i] <= theta_K_min && theta_K_dot[i] <= 0.0) theta_K_dot[i] = 0.0;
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

  /* SPIDController.advance: forward Euler, θ̂_J clipped to its box, θ̂_K to ≥ θ_K,min */
  void advance(double *x, const double *derivative, double dt) override {
    for (int k = 0; k < size; ++k) x[k] = x[k] + dt * derivative[k];
    for (int k = 0; k < l; ++k) {
      double value = x[at_J + k];
      value = value < theta_J_max[k] ? value : (value != value ? value : theta_J_max[k]);
      value = value > theta_J_min[k] ? value : (value != value ? value : theta_J_min[k]);
      x[at_J + k] = value;
    }
    for (int i = 0; i < n; ++i) {
      double value = x[at_K + i];
      x[at_K + i] = value > theta_K_min ? value : (value != value ? value : theta_K_min);
    }
  }
};

/* Controller kind codes of rled_control.compiled.describe. */
enum ControllerCode { SPID_CODE = 0 };

/* ------------------------------------------------------------------------ the closed loop */
enum SampledStatus { CONTINUE = 0, FINISHED = 1, DIVERGED = 2 };

struct Loop {
  Arm arm;
  Plant plant;
  std::unique_ptr<ControllerKernel> controller;
  int n, m, plant_size, size;
  std::vector<double> X, u, I_d, controller_derivative, seen_X, seen_qd;
  std::vector<double> k1, k2, k3, k4, trial;

  Loop(const long long *arm_ints, Py_ssize_t arm_int_count, Reader &arm_floats,
       Reader &plant_floats, int controller_code, const long long *controller_ints,
       Py_ssize_t controller_int_count, const long long *pointers, Reader &controller_floats)
      : arm(arm_ints, arm_int_count, arm_floats), plant(arm.n, plant_floats) {
    arm_floats.finish("arm description");
    plant_floats.finish("plant description");
    if (controller_code != SPID_CODE) throw std::runtime_error("unknown controller code");
    controller.reset(new SPID(controller_ints, controller_int_count, pointers, controller_floats));
    controller_floats.finish("controller description");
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

/* ------------------------------------------------------------------------ Python module */
namespace {

using rled::Loop;
using rled::Reader;

const char *CAPSULE = "rled_closed_loop.Loop";

struct Buffer {
  Py_buffer view;
  bool held = false;
  std::vector<double> copy;  // a strided input, made contiguous
  double *data = nullptr;
  Py_ssize_t count = 0;
  ~Buffer() {
    if (held) PyBuffer_Release(&view);
  }
};

/* a float64 buffer; ``expected`` < 0 accepts any length; a strided input is copied */
int get_buffer(PyObject *object, Buffer &buffer, Py_ssize_t expected, bool writable,
               const char *what) {
  int flags = PyBUF_FORMAT | PyBUF_STRIDES | (writable ? PyBUF_WRITABLE : 0);
  if (PyObject_GetBuffer(object, &buffer.view, flags) != 0) return -1;
  buffer.held = true;
  const char *format = buffer.view.format;
  size_t length = format ? std::strlen(format) : 0;
  if (buffer.view.itemsize != (Py_ssize_t)sizeof(double) || length == 0 ||
      format[length - 1] != 'd') {
    PyErr_Format(PyExc_TypeError, "%s: expected float64 values", what);
    return -1;
  }
  buffer.count = buffer.view.len / (Py_ssize_t)sizeof(double);
  if (expected >= 0 && buffer.count != expected) {
    PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", what, expected,
                 buffer.count);
    return -1;
  }
  if (PyBuffer_IsContiguous(&buffer.view, 'C')) {
    buffer.data = (double *)buffer.view.buf;
    return 0;
  }
  if (writable || buffer.view.ndim != 1) {
    PyErr_Format(PyExc_ValueError, "%s: expected a contiguous array", what);
    return -1;
  }
  buffer.copy.resize(buffer.count);
  const char *base = (const char *)buffer.view.buf;
  for (Py_ssize_t i = 0; i < buffer.count; ++i)
    buffer.copy[i] = *(const double *)(base + i * buffer.view.strides[0]);
  buffer.data = buffer.copy.data();
  return 0;
}

int get_integers(PyObject *object, Py_buffer &view, const char *what) {
  if (PyObject_GetBuffer(object, &view, PyBUF_FORMAT | PyBUF_C_CONTIGUOUS) != 0) return -1;
  const char *format = view.format;
  size_t length = format ? std::strlen(format) : 0;
  if (view.itemsize != 8 || length == 0 ||
      (format[length - 1] != 'q' && format[length - 1] != 'l')) {
    PyBuffer_Release(&view);
    PyErr_Format(PyExc_TypeError, "%s: expected int64 values", what);
    return -1;
  }
  return 0;
}

Loop *get_loop(PyObject *capsule) {
  return (Loop *)PyCapsule_GetPointer(capsule, CAPSULE);
}

void delete_loop(PyObject *capsule) {
  delete (Loop *)PyCapsule_GetPointer(capsule, CAPSULE);
}

bool arguments(Py_ssize_t given, Py_ssize_t expected, const char *name) {
  if (given == expected) return true;
  PyErr_Format(PyExc_TypeError, "%s takes %zd arguments, got %zd", name, expected, given);
  return false;
}

/* new_loop(arm_ints, arm_floats, plant_floats, controller_code, controller_ints,
 *          pointers, controller_floats) -> capsule */
PyObject *new_loop(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 7, "new_loop")) return NULL;
  Py_buffer arm_ints, controller_ints, pointers;
  Buffer arm_floats, plant_floats, controller_floats;
  if (get_integers(args[0], arm_ints, "arm_ints") != 0) return NULL;
  if (get_integers(args[4], controller_ints, "controller_ints") != 0) {
    PyBuffer_Release(&arm_ints);
    return NULL;
  }
  if (get_integers(args[5], pointers, "pointers") != 0) {
    PyBuffer_Release(&arm_ints);
    PyBuffer_Release(&controller_ints);
    return NULL;
  }
  long code = PyLong_AsLong(args[3]);
  PyObject *result = NULL;
  if (!(code == -1 && PyErr_Occurred()) && pointers.len == 5 * 8 &&
      get_buffer(args[1], arm_floats, -1, false, "arm_floats") == 0 &&
      get_buffer(args[2], plant_floats, -1, false, "plant_floats") == 0 &&
      get_buffer(args[6], controller_floats, -1, false, "controller_floats") == 0) {
    try {
      Reader arm_reader(arm_floats.data, arm_floats.count);
      Reader plant_reader(plant_floats.data, plant_floats.count);
      Reader controller_reader(controller_floats.data, controller_floats.count);
      Loop *loop = new Loop((const long long *)arm_ints.buf, arm_ints.len / 8, arm_reader,
                            plant_reader, (int)code, (const long long *)controller_ints.buf,
                            controller_ints.len / 8, (const long long *)pointers.buf,
                            controller_reader);
      result = PyCapsule_New(loop, CAPSULE, delete_loop);
      if (result == NULL) delete loop;
    } catch (const std::exception &error) {
      PyErr_SetString(PyExc_ValueError, error.what());
    }
  } else if (!PyErr_Occurred()) {
    PyErr_SetString(PyExc_ValueError, "pointers: expected 5 function addresses");
  }
  PyBuffer_Release(&arm_ints);
  PyBuffer_Release(&controller_ints);
  PyBuffer_Release(&pointers);
  return result;
}

/* sizes(loop) -> (n, m, plant state size, controller state size) */
PyObject *sizes(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 1, "sizes")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  return Py_BuildValue("(iiii)", loop->n, loop->m, loop->plant_size, loop->controller->size);
}

/* measure(loop, q, X_out) */
PyObject *measure(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 3, "measure")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  Buffer q, X;
  if (get_buffer(args[1], q, loop->n, false, "q") || get_buffer(args[2], X, loop->m, true, "X"))
    return NULL;
  loop->arm.position(q.data, X.data);
  Py_RETURN_NONE;
}

/* plant_derivative(loop, xp, u, out) */
PyObject *plant_derivative(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 4, "plant_derivative")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  Buffer x, u, out;
  if (get_buffer(args[1], x, loop->plant_size, false, "state") ||
      get_buffer(args[2], u, loop->n, false, "u") ||
      get_buffer(args[3], out, loop->plant_size, true, "out"))
    return NULL;
  loop->plant.derivative(loop->arm, x.data, u.data, out.data);
  Py_RETURN_NONE;
}

/* controller_step(loop, X, q, qd, I, xc, u_out, xc_dot_out, I_d_out, I_d_dot_out) */
PyObject *controller_step(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 10, "controller_step")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  int n = loop->n, c = loop->controller->size;
  Buffer X, q, qd, I, xc, u, xc_dot, I_d, I_d_dot;
  if (get_buffer(args[1], X, loop->m, false, "X") || get_buffer(args[2], q, n, false, "q") ||
      get_buffer(args[3], qd, n, false, "qd") || get_buffer(args[4], I, n, false, "I") ||
      get_buffer(args[5], xc, c, false, "state") || get_buffer(args[6], u, n, true, "u") ||
      get_buffer(args[7], xc_dot, c, true, "state_derivative") ||
      get_buffer(args[8], I_d, n, true, "I_d") || get_buffer(args[9], I_d_dot, n, true, "I_d_dot"))
    return NULL;
  loop->controller->step(X.data, q.data, qd.data, I.data, xc.data, u.data, xc_dot.data,
                         I_d.data, I_d_dot.data);
  Py_RETURN_NONE;
}

/* controller_advance(loop, state, state_derivative, dt): the digital controller's update
 * ξ ← Π(ξ + Δt ξ̇) (Controller.advance), in place on state */
PyObject *controller_advance(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 4, "controller_advance")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  int c = loop->controller->size;
  Buffer xc, xc_dot;
  if (get_buffer(args[1], xc, c, true, "state") ||
      get_buffer(args[2], xc_dot, c, false, "state_derivative"))
    return NULL;
  double dt = PyFloat_AsDouble(args[3]);
  if (dt == -1.0 && PyErr_Occurred()) return NULL;
  loop->controller->advance(xc.data, xc_dot.data, dt);
  Py_RETURN_NONE;
}

/* time_step(loop, X, q, qd, I, xc, count) -> seconds per controller step, timed in here */
PyObject *time_step(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 7, "time_step")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  int n = loop->n, c = loop->controller->size;
  Buffer X, q, qd, I, xc;
  if (get_buffer(args[1], X, loop->m, false, "X") || get_buffer(args[2], q, n, false, "q") ||
      get_buffer(args[3], qd, n, false, "qd") || get_buffer(args[4], I, n, false, "I") ||
      get_buffer(args[5], xc, c, false, "state"))
    return NULL;
  long count = PyLong_AsLong(args[6]);
  if (count < 1) {
    if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "count must be >= 1");
    return NULL;
  }
  std::vector<double> u(n), derivative(c), I_d(n);
  auto start = std::chrono::steady_clock::now();
  Py_BEGIN_ALLOW_THREADS;
  for (long i = 0; i < count; ++i)
    loop->controller->step(X.data, q.data, qd.data, I.data, xc.data, u.data(), derivative.data(),
                           I_d.data(), nullptr);
  Py_END_ALLOW_THREADS;
  std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start;
  return PyFloat_FromDouble(elapsed.count() / (double)count);
}

/* rhs(loop, t, x, dx_out) -> True when the derivative is finite */
PyObject *rhs(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 4, "rhs")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  Buffer x, dx;
  if (get_buffer(args[2], x, loop->size, false, "x") ||
      get_buffer(args[3], dx, loop->size, true, "dx"))
    return NULL;
  if (loop->rhs(x.data, dx.data)) Py_RETURN_TRUE;
  Py_RETURN_FALSE;
}

/* outputs(loop, states (N, size), X_out (N, m), I_d_out (N, n), u_out (N, n)) */
PyObject *outputs(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 5, "outputs")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  Buffer states, X, I_d, u;
  if (get_buffer(args[1], states, -1, false, "states")) return NULL;
  Py_ssize_t rows = states.count / loop->size;
  if (rows * loop->size != states.count || states.view.ndim != 2) {
    PyErr_SetString(PyExc_ValueError, "states: expected (N, size) rows");
    return NULL;
  }
  if (get_buffer(args[2], X, rows * loop->m, true, "X") ||
      get_buffer(args[3], I_d, rows * loop->n, true, "I_d") ||
      get_buffer(args[4], u, rows * loop->n, true, "u"))
    return NULL;
  Py_BEGIN_ALLOW_THREADS;
  for (Py_ssize_t k = 0; k < rows; ++k)
    loop->outputs(states.data + k * loop->size, X.data + k * loop->m, I_d.data + k * loop->n,
                  u.data + k * loop->n);
  Py_END_ALLOW_THREADS;
  Py_RETURN_NONE;
}

/* sampled(loop, xp, xc, first, last, count, period, horizon, substeps, stride, noise,
 *         position_std, velocity_std, max_state, max_joint_velocity,
 *         record_t, record_x, record_X, record_I_d, record_u, recorded)
 *   -> (next sample, recorded, status)
 * Samples first..last of simulation._run_sampled, xp and xc updated in place; noise is None
 * or (last - first + 1, m + n) standard normal draws (X's, then q̇'s, per sample). */
PyObject *sampled(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 21, "sampled")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  int n = loop->n, m = loop->m, plant_size = loop->plant_size;
  int c = loop->controller->size, size = loop->size;
  Buffer xp, xc, noise, record_t, record_x, record_X, record_I_d, record_u;
  if (get_buffer(args[1], xp, plant_size, true, "xp") ||
      get_buffer(args[2], xc, c, true, "xc"))
    return NULL;
  long long first = PyLong_AsLongLong(args[3]), last = PyLong_AsLongLong(args[4]);
  long long count = PyLong_AsLongLong(args[5]);
  double period = PyFloat_AsDouble(args[6]), horizon = PyFloat_AsDouble(args[7]);
  long long substeps = PyLong_AsLongLong(args[8]), stride = PyLong_AsLongLong(args[9]);
  bool noisy = args[10] != Py_None;
  double position_std = PyFloat_AsDouble(args[11]), velocity_std = PyFloat_AsDouble(args[12]);
  double max_state = PyFloat_AsDouble(args[13]);
  double max_joint_velocity = PyFloat_AsDouble(args[14]);
  long long recorded = PyLong_AsLongLong(args[20]);
  if (PyErr_Occurred()) return NULL;
  if (first < 0 || last < first || last > count || substeps < 1 || stride < 1) {
    PyErr_SetString(PyExc_ValueError, "sampled: bad sample range, substeps or stride");
    return NULL;
  }
  if (noisy && get_buffer(args[10], noise, (last - first + 1) * (m + n), false, "noise"))
    return NULL;
  if (get_buffer(args[15], record_t, -1, true, "record_t")) return NULL;
  Py_ssize_t rows = record_t.count;
  if (get_buffer(args[16], record_x, rows * size, true, "record_x") ||
      get_buffer(args[17], record_X, rows * m, true, "record_X") ||
      get_buffer(args[18], record_I_d, rows * n, true, "record_I_d") ||
      get_buffer(args[19], record_u, rows * n, true, "record_u"))
    return NULL;
  long long k = first;
  int status = rled::CONTINUE;
  bool overflow = false;
  Py_BEGIN_ALLOW_THREADS;
  double *p = xp.data, *x = xc.data;
  double *X = loop->X.data(), *u = loop->u.data(), *I_d = loop->I_d.data();
  double *derivative = loop->controller_derivative.data();
  for (; k <= last; ++k) {
    double t = (double)k * period;
    if (t > horizon) t = horizon;  // min(k * period, horizon)
    loop->arm.position(p, X);
    const double *seen_X = X, *seen_qd = p + n;
    if (noisy) {
      const double *draws = noise.data + (k - first) * (m + n);
      for (int i = 0; i < m; ++i) loop->seen_X[i] = X[i] + position_std * draws[i];
      for (int i = 0; i < n; ++i) loop->seen_qd[i] = p[n + i] + velocity_std * draws[m + i];
      seen_X = loop->seen_X.data();
      seen_qd = loop->seen_qd.data();
    }
    loop->controller->step(seen_X, p, seen_qd, p + 2 * n, x, u, derivative, I_d, nullptr);
    loop->plant.clip(u);
    if (k % stride == 0 || k == count) {
      if (recorded >= rows) {
        overflow = true;
        break;
      }
      record_t.data[recorded] = t;
      std::memcpy(record_x.data + recorded * size, p, sizeof(double) * plant_size);
      std::memcpy(record_x.data + recorded * size + plant_size, x, sizeof(double) * c);
      std::memcpy(record_X.data + recorded * m, X, sizeof(double) * m);
      std::memcpy(record_I_d.data + recorded * n, I_d, sizeof(double) * n);
      std::memcpy(record_u.data + recorded * n, u, sizeof(double) * n);
      ++recorded;
    }
    if (k == count) {
      status = rled::FINISHED;
      break;
    }
    double dt = horizon - t;
    if (period < dt) dt = period;  // min(period, horizon - t)
    double h = dt / (double)substeps;
    for (long long j = 0; j < substeps; ++j) loop->rk4(p, u, h);
    loop->controller->advance(x, derivative, dt);
    if (!loop->within_bounds(p, x, max_state, max_joint_velocity)) {
      status = rled::DIVERGED;
      break;
    }
  }
  Py_END_ALLOW_THREADS;
  if (overflow) {
    PyErr_SetString(PyExc_ValueError, "sampled: the record arrays are full");
    return NULL;
  }
  return Py_BuildValue("(LLi)", k, recorded, status);
}

PyMethodDef methods[] = {
    {"new_loop", (PyCFunction)(void (*)(void))new_loop, METH_FASTCALL, NULL},
    {"sizes", (PyCFunction)(void (*)(void))sizes, METH_FASTCALL, NULL},
    {"measure", (PyCFunction)(void (*)(void))measure, METH_FASTCALL, NULL},
    {"plant_derivative", (PyCFunction)(void (*)(void))plant_derivative, METH_FASTCALL, NULL},
    {"controller_step", (PyCFunction)(void (*)(void))controller_step, METH_FASTCALL, NULL},
    {"controller_advance", (PyCFunction)(void (*)(void))controller_advance, METH_FASTCALL,
     NULL},
    {"time_step", (PyCFunction)(void (*)(void))time_step, METH_FASTCALL, NULL},
    {"rhs", (PyCFunction)(void (*)(void))rhs, METH_FASTCALL, NULL},
    {"outputs", (PyCFunction)(void (*)(void))outputs, METH_FASTCALL, NULL},
    {"sampled", (PyCFunction)(void (*)(void))sampled, METH_FASTCALL, NULL},
    {NULL, NULL, 0, NULL}};

struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "rled_closed_loop", NULL, -1, methods};

}  // namespace

PyMODINIT_FUNC PyInit_rled_closed_loop(void) { return PyModule_Create(&module); }
