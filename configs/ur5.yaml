# Worked example: regulate the UR5 (example-robot-data), tip tool0
# from q0 to a target 0.45 m away, with the kinematics and the motors uncertain:
# initial link-length estimates off by 10-20 % and motor-constant estimates off by 15-30 %
# (drawn by rled_control.design.uncertainty, seed 7; bounds enclose truth and estimate).
# Motor data are stated below (the UR5's motors are not in its URDF); they, the damping and the gains were chosen
# by the documented rules of rled_control.design.defaults and rounded to 4 digits:
#   rled-control run --robot ur5 --tip tool0 --target 0.8037 -0.1838 0.219 --q0 -0.7667 0.8676 -1.8966 4.3607 1.8503 3.255 \
#     --kinematic-error 0.2 --actuator-error 0.3 --seed 7
# builds the same scenario unrounded. Run this one with:  rled-control run configs/ur5.yaml
name: ur5_worked_example
description: >-
  UR5 (example-robot-data), tip tool0: tip regulation with +-20 % link-length and +-30 % actuator-parameter errors.
robot:
  example_robot_data: ur5
  tip: tool0
  task_axes: xyz
  gravity: [0.0, 0.0, -9.81]  # [m/s^2]

# TRUE motors, one per joint (base first), unknown to the controller: a DC motor per joint
# sized so 5 A holds twice the worst gravity torque and accelerates the largest inertia
# at 20 rad/s^2; R = 2 Ohm, L/R = 40 ms, K_E = K_N (SI units).
actuators:
  L: [0.08, 0.08, 0.08, 0.08, 0.08, 0.08]  # [H]
  R: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0]  # [Ohm]
  K_E: [16.47, 23.14, 6.323, 1.02, 1.013, 0.1]  # [V s/rad]
  K_N: [16.47, 23.14, 6.323, 1.02, 1.013, 0.1]  # [N m/A]
  voltage_limit: null
damping: [2.059, 1.999, 0.4307, 0.1275, 0.1266, 0.008568]  # [N m s/rad] true viscous damping B, 0.5 x the largest joint inertia

# The controller's INITIAL estimates: link lengths 10-20 % wrong, motors 15-30 % wrong.
estimates:
  theta_J:  # [m]   (true value in the comment)
    shoulder_lift_joint.y: 0.1535  # true 0.1358
    elbow_joint.y: -0.1421  # true -0.1197
    elbow_joint.z: 0.4677  # true 0.425
    wrist_1_joint.z: 0.4637  # true 0.3922
    wrist_2_joint.y: 0.1097  # true 0.093
    wrist_3_joint.z: 0.1085  # true 0.09465
    wrist_3_link-tool0_fixed_joint.y: 0.09302  # true 0.0823
  L_hat: [0.06195, 0.06136, 0.05605, 0.1015, 0.06053, 0.1039]  # [H]
  R_hat: [1.687, 1.689, 1.546, 2.44, 1.425, 2.489]  # [Ohm]
  K_E_hat: [18.97, 19.0, 7.927, 0.8366, 0.8049, 0.08494]  # [V s/rad]
  K_N_hat: [11.83, 28.38, 8.075, 1.271, 0.7483, 0.1164]  # [N m/A] theta_K(0) in I_d (eq. 9)
  K_N_prime_hat: [11.83, 28.38, 8.075, 1.271, 0.7483, 0.1164]  # [N m/A] K'_N(0) in u (eq. 36)
bounds:  # projection (eq. 14): they contain both the truth and the initial estimate
  theta_J_min:
    shoulder_lift_joint.y: 0.09868
    elbow_joint.y: -0.1761
    elbow_joint.z: 0.33
    wrist_1_joint.z: 0.3038
    wrist_2_joint.y: 0.0644
    wrist_3_joint.z: 0.06572
    wrist_3_link-tool0_fixed_joint.y: 0.05584
  theta_J_max:
    shoulder_lift_joint.y: 0.1907
    elbow_joint.y: -0.08576
    elbow_joint.z: 0.5627
    wrist_1_joint.z: 0.5521
    wrist_2_joint.y: 0.1383
    wrist_3_joint.z: 0.1375
    wrist_3_link-tool0_fixed_joint.y: 0.1195
  theta_K_min: 0.0001164  # [N m/A]
# Gains by the rules of rled_control.design.defaults (scaled from the inertias and the start's Jacobian).
gains:
  k_p: 20.98
  K_v: [47560.0, 46170.0, 9949.0, 2946.0, 2925.0, 197.9]
  K_I: [332.0, 322.2, 69.43, 20.56, 20.41, 1.381]
  Lambda: 214.9
  alpha: 45.56
  K_D: [16.87, 16.89, 15.46, 24.4, 14.25, 24.89]
  L_1: 1.0
  L_2: [1.183, 2.838, 0.8075, 0.1271, 0.07483, 0.01164]
  L_L: [0.01549, 0.01534, 0.01401, 0.02538, 0.01513, 0.02597]
  L_R: [0.4217, 0.4223, 0.3864, 0.61, 0.3562, 0.6222]
  L_E: [4.744, 4.751, 1.982, 0.2091, 0.2012, 0.02124]
  L_N: [2.957, 7.096, 2.019, 0.3178, 0.1871, 0.02909]
saturation:  # linear up to knee*gamma, saturated beyond gamma [m]
  name: linear_saturation
  params: {gamma: 0.02948, knee: 0.5}
initial_state:
  q0: [-0.7667, 0.8676, -1.8966, 4.3607, 1.8503, 3.255]  # [rad] the most manipulable of a seeded sample (rled_control.design.from_arm)
target: [0.8037, -0.1838, 0.219]  # [m] X_d, the tip of a reachable configuration
horizon: 10.0  # [s]
simulation:
  mode: continuous
  method: LSODA
  rtol: 1e-06
  atol: 1e-06
