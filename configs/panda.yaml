# Worked example: regulate the Franka Panda (example-robot-data), tip panda_hand_tcp, fingers locked at 0
# from q0 to a target 0.33 m away, with the kinematics and the motors uncertain:
# initial link-length estimates off by 10-20 % and motor-constant estimates off by 15-30 %
# (drawn by rled_control.design.uncertainty, seed 7; bounds enclose truth and estimate).
# Motor data are stated below (the Panda's motors are not in its URDF); they, the damping and the gains were chosen
# by the documented rules of rled_control.design.defaults and rounded to 4 digits:
#   rled-control run --robot panda --tip panda_hand_tcp --target -0.1566 0.1783 0.3766 --q0 1.5631 -1.3692 1.0116 -1.8146 -0.0046 0.9592 1.9911 \
#     --kinematic-error 0.2 --actuator-error 0.3 --seed 7
# builds the same scenario unrounded. Run this one with:  rled-control run configs/panda.yaml
name: panda_worked_example
description: >-
  Franka Panda (example-robot-data), tip panda_hand_tcp, fingers locked at 0: tip regulation with +-20 % link-length and +-30 % actuator-parameter errors.
robot:
  example_robot_data: panda
  tip: panda_hand_tcp
  task_axes: xyz
  gravity: [0.0, 0.0, -9.81]  # [m/s^2]
  locked_joints: {panda_finger_joint1: 0.0, panda_finger_joint2: 0.0}  # [m] the fingers, off the chain to the tip

# TRUE motors, one per joint (base first), unknown to the controller: a DC motor per joint
# sized so 5 A holds twice the worst gravity torque and accelerates the largest inertia
# at 20 rad/s^2; R = 2 Ohm, L/R = 40 ms, K_E = K_N (SI units).
actuators:
  L: [0.08, 0.08, 0.08, 0.08, 0.08, 0.08, 0.08]  # [H]
  R: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]  # [Ohm]
  K_E: [14.57, 22.23, 10.66, 9.045, 1.034, 1.147, 0.1]  # [V s/rad]
  K_N: [14.57, 22.23, 10.66, 9.045, 1.034, 1.147, 0.1]  # [N m/A]
  voltage_limit: null
damping: [1.821, 1.803, 0.7484, 0.5183, 0.02846, 0.02766, 0.003342]  # [N m s/rad] true viscous damping B, 0.5 x the largest joint inertia

# The controller's INITIAL estimates: link lengths 10-20 % wrong, motors 15-30 % wrong.
estimates:
  theta_J:  # [m]   (true value in the comment)
    panda_joint3.y: -0.3571  # true -0.316
    panda_joint4.x: 0.09796  # true 0.0825
    panda_joint5.x: -0.09079  # true -0.0825
    panda_joint5.y: 0.4539  # true 0.384
    panda_joint7.x: 0.1038  # true 0.088
    panda_joint8.z: 0.1227  # true 0.107
    panda_hand_tcp_joint.z: 0.1169  # true 0.1034
  L_hat: [0.06195, 0.06136, 0.05605, 0.1015, 0.06053, 0.1039, 0.06542]  # [H]
  R_hat: [2.454, 1.56, 2.575, 2.489, 1.546, 1.551, 1.626]  # [Ohm]
  K_E_hat: [11.95, 26.8, 9.057, 6.562, 0.8552, 1.365, 0.1282]  # [V s/rad]
  K_N_hat: [12.19, 27.37, 13.07, 11.58, 1.245, 1.422, 0.08411]  # [N m/A] theta_K(0) in I_d (eq. 9)
  K_N_prime_hat: [12.19, 27.37, 13.07, 11.58, 1.245, 1.422, 0.08411]  # [N m/A] K'_N(0) in u (eq. 36)
bounds:  # projection (eq. 14): they contain both the truth and the initial estimate
  theta_J_min:
    panda_joint3.y: -0.4303
    panda_joint4.x: 0.056
    panda_joint5.x: -0.1173
    panda_joint5.y: 0.2972
    panda_joint7.x: 0.0604
    panda_joint8.z: 0.0756
    panda_hand_tcp_joint.z: 0.07272
  theta_J_max:
    panda_joint3.y: -0.2428
    panda_joint4.x: 0.1245
    panda_joint5.x: -0.056
    panda_joint5.y: 0.5407
    panda_joint7.x: 0.1314
    panda_joint8.z: 0.1541
    panda_hand_tcp_joint.z: 0.1476
  theta_K_min: 8.411e-05  # [N m/A]
# Gains by the rules of rled_control.design.defaults (scaled from the inertias and the start's Jacobian).
gains:
  k_p: 9.114
  K_v: [50870.0, 50350.0, 20900.0, 14470.0, 794.7, 772.6, 93.34]
  K_I: [322.9, 319.6, 132.7, 100.0, 13.83, 17.72, 0.5924]
  Lambda: 236.3
  alpha: 46.16
  K_D: [24.54, 15.6, 25.75, 24.89, 15.46, 15.51, 16.26]
  L_1: 1.0
  L_2: [1.219, 2.737, 1.307, 1.158, 0.1245, 0.1422, 0.008411]
  L_L: [0.01549, 0.01534, 0.01401, 0.02538, 0.01513, 0.02597, 0.01635]
  L_R: [0.6136, 0.39, 0.6438, 0.6222, 0.3864, 0.3877, 0.4064]
  L_E: [2.987, 6.7, 2.264, 1.641, 0.2138, 0.3413, 0.03205]
  L_N: [3.046, 6.843, 3.268, 2.896, 0.3114, 0.3555, 0.02103]
saturation:  # linear up to knee*gamma, saturated beyond gamma [m]
  name: linear_saturation
  params: {gamma: 0.03381, knee: 0.5}
initial_state:
  q0: [1.5631, -1.3692, 1.0116, -1.8146, -0.0046, 0.9592, 1.9911]  # [rad] the most manipulable of a seeded sample (rled_control.design.from_arm)
target: [-0.1566, 0.1783, 0.3766]  # [m] X_d, the tip of a reachable configuration
horizon: 10.0  # [s]
simulation:
  mode: continuous
  method: LSODA
  rtol: 1e-06
  atol: 1e-06
