/* The true arm: a Pinocchio Model rebuilt joint by joint from the arm's own pin.Model
 * (rled_control.compiled.describe.describe_arm), its forward kinematics X = h(q) and ABA. */
#pragma once

#include "common.hpp"

namespace rled {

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
   * floats: layout::ArmFloats (rled_control.compiled.packing.ARM_FLOATS). */
  Arm(const long long *ints, std::ptrdiff_t int_count, const double *float_data,
      std::ptrdiff_t float_count) {
    std::ptrdiff_t at = 0;
    auto next = [&]() -> long long {
      if (at >= int_count) throw std::runtime_error("arm description: integer array too short");
      return ints[at++];
    };
    n = (int)next();
    m = (int)next();
    tip_parent = (pinocchio::JointIndex)next();
    for (int i = 0; i < m; ++i) axes.push_back((int)next());
    const layout::ArmFloats field(n, m, 0);
    const Floats floats(float_data, float_count, field.size, "arm description");
    Eigen::Vector3d gravity;
    for (int i = 0; i < 3; ++i) gravity[i] = floats.at(field.gravity, i);
    for (int j = 0; j < n; ++j) {
      int code = (int)next();
      pinocchio::JointIndex parent = (pinocchio::JointIndex)next();
      idx_q.push_back((int)next());
      idx_v.push_back((int)next());
      nq.push_back((int)next());
      Eigen::Matrix3d rotation, inertia;
      Eigen::Vector3d translation, axis, lever;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
          rotation(r, c) = floats.at(field.joint_rotation, 9 * j + 3 * r + c);
          inertia(r, c) = floats.at(field.body_inertia, 9 * j + 3 * r + c);
        }
      for (int i = 0; i < 3; ++i) {
        translation[i] = floats.at(field.joint_translation, 3 * j + i);
        axis[i] = floats.at(field.joint_axis, 3 * j + i);
        lever[i] = floats.at(field.body_lever, 3 * j + i);
      }
      double mass = floats.at(field.body_mass, j);
      double armature = floats.at(field.armature, j);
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
      for (int c = 0; c < 3; ++c) tip_rotation(r, c) = floats.at(field.tip_rotation, 3 * r + c);
    Eigen::Vector3d tip_translation;
    for (int i = 0; i < 3; ++i) tip_translation[i] = floats.at(field.tip_translation, i);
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

}  // namespace rled
