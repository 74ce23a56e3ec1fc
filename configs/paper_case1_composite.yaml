# Liu & Poignet's Section IV, case 1 (configs/paper_case1.yaml), plus ONE extension of the
# paper's law: the composite kinematic term (DESIGN.md section 5),
#
#   theta_J_hat' = Phi_1 L_1 [Y_J^T(q, qd) s(e) - Y_h^T(q) Gamma (h(q, theta_J_hat) - X)],
#
# which also drives the believed tip h(q, theta_J_hat) onto the measured tip X. Everything
# else is the paper's case 1, value for value. With the paper's law (Gamma = 0) the believed
# tip stops 29 mm from the true one when the arm stops; here it lands on it while the
# regulation converges as in the paper. Run it with:
#   rled-control run configs/paper_case1_composite.yaml --html out/paper_case1_composite.html
name: paper_case1_composite
description: >-
  Liu & Poignet Section IV, case 1 (Figs. 3-4) with the composite kinematic term
  (Gamma = 15.6, an extension of the paper's law): the believed tip converges onto the
  true one while the regulation converges.

# The TRUE arm, unknown to the controller. The URDF holds the paper's masses, lengths and CoMs
# (m1 = 17.4, m2 = 4.8, m_o = 2 kg; l1 = l2 = 0.4318, l_o = 0.2 m; l_c1 = 0.068, l_c2 = 0.07,
# l_co = 0.1 m; grasp angle q0 = 30 deg) [paper], with
#   A2: uniform-rod inertias I = m l^2 / 12 about each CoM (links 1, 2 and the object),
#   A3: the object rigid on link 2's tip at angle q0 to link 2, its CoM l_co along it.
robot:
  urdf: ../robots/urdf/liu_poignet_2link.urdf  # relative to this file
  # A3/A4: the task point is the object's far end; frame `tip` on link 2 at
  # (l2 + l_o cos q0, l_o sin q0, 0), so theta_J = (joint2.x, tip_joint.x, tip_joint.y)
  # = (l1, l2 + l_o cos q0, l_o sin q0) = (0.4318, 0.605005, 0.1) m (true values).
  tip: tip
  task_axes: xy  # A1: the arm moves in the vertical x-y plane of the base
  gravity: [0.0, -9.81, 0.0]  # A1: 9.81 m/s^2 along -y of the base

# TRUE motors [paper]: L = diag(1, 1), R = diag(15, 15), K_E = diag(10, 8), K_N = diag(10, 8).
actuators:
  L: [1.0, 1.0]  # [H]
  R: [15.0, 15.0]  # [Ohm]
  K_E: [10.0, 8.0]  # [V s/rad]
  K_N: [10.0, 8.0]  # [N m/A]
  voltage_limit: null  # the paper applies no voltage limit

damping: [1.0, 1.0]  # A5: B = diag(1, 1) [N m s/rad] (the paper gives no value)

# The paper's plant has no joint limits: no hard stops (the URDF's +-pi are placeholders).
joint_limits:
  stops: false

# The controller's INITIAL estimates (case 1) [paper].
estimates:
  # A4: the paper's wrong kinematics l1 = l2 = 0.5 m, l_o = 0.25 m, q0 = 45 deg mapped onto
  # the URDF's parameters (l1, l2 + l_o cos q0, l_o sin q0), computed exactly:
  #   0.5 + 0.25 cos 45 deg = 0.6767766952966369,  0.25 sin 45 deg = 0.17677669529663687
  # (DESIGN.md rounds them to 0.6768 and 0.1768).
  theta_J:
    joint2.x: 0.5  # [m]
    tip_joint.x: 0.6767766952966369  # [m]
    tip_joint.y: 0.17677669529663687  # [m]
  L_hat: [2.5, 2.5]  # [H]
  R_hat: [10.0, 12.0]  # [Ohm]
  K_E_hat: [15.0, 10.0]  # [V s/rad]
  K_N_hat: [15.0, 12.0]  # [N m/A]  theta_K(0), diagonal of K_N_hat in I_d (eq. 9)
  K_N_prime_hat: [15.0, 12.0]  # [N m/A]  K'_N_hat(0) in u (eq. 36); the paper: K_N_hat = K'_N_hat

# A7: projection bounds (the paper gives none): theta_J in [0.1, 1.0] x [0.1, 1.2] x [-0.5, 0.5]
# m and theta_K >= 1e-3; they contain both the true and the estimated parameters.
bounds:
  theta_J_min:
    joint2.x: 0.1
    tip_joint.x: 0.1
    tip_joint.y: -0.5
  theta_J_max:
    joint2.x: 1.0
    tip_joint.x: 1.2
    tip_joint.y: 0.5
  theta_K_min: 1.0e-3  # [N m/A]

# Gains [paper]: K_p = 200 I, K_v = 1000 I, K_I = 260 I, alpha = 5, Lambda = 12 I, K_D = 300 I,
# L_1 = L_2 = I, L_R = L_E = L_N = 3 I. A number applies to every joint (or parameter).
gains:
  k_p: 200.0
  K_v: 1000.0
  K_I: 260.0
  Lambda: 12.0  # [1/s]
  alpha: 5.0
  K_D: 300.0  # [V/A]
  L_1: 1.0
  L_2: 1.0
  L_L: 3.0  # A8: the paper gives L_R, L_E, L_N only; L_L = 3 I like them
  L_R: 3.0
  L_E: 3.0
  L_N: 3.0
  # The extension: Gamma by the rule of rled_control.design.defaults.composite_gain on the paper's
  # gains, c_Gamma r / (L_1 sigma_h^2) = 10 x 3.12 / 2 = 15.6 (r = K_I Lambda / K_v =
  # 3.12 1/s, sigma_h^2 = max lambda_max(Y_h Y_h^T) = 2 for this arm): the believed tip's
  # fastest identification rate L_1 Gamma sigma_h^2 is 10 times the slow closed-loop rate.
  Gamma: 15.6

saturation:
  name: tanh  # A6: s(e) = tanh(e) elementwise, S(e) = ln cosh(e) (the paper shows a shape only)
  params: {}

# A9: at t = 0, qd = 0, I = 0, v = 0, z = 0 (fixed by the simulator); q(0) from inverse
# kinematics of X0 = (0.8, 0.32) m [paper] on the TRUE model, on the branch with q2 > 0.
initial_state:
  X0: [0.8, 0.32]  # [m]
  ik_branch: {joint: joint2, sign: positive}

target: [0.5, 0.55]  # [m] X_d [paper]
horizon: 10.0  # [s] A10 (the paper's figures span 10 s)

simulation:
  mode: continuous  # the controller runs inside the ODE (the paper's continuous-time law)
  method: LSODA
  rtol: 1.0e-8
  atol: 1.0e-10
  sample_rate: 1000.0  # [Hz] (sampled mode only)
  output_rate: 1000.0  # [Hz] stored trajectory
  noise: null  # the paper simulates noise-free measurements
  camera: null  # the paper's X is exact and instantaneous (no frame rate, no latency)
