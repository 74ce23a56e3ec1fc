name: planar_3link_tip
description: regulate 'tip' of planar_3link to [0.1082, -0.7797] m; kinematic error
  0, actuator error 0, seed 0; motors, damping and gains by the rules of rled_control.design.defaults
robot:
  urdf: {urdf}
  example_robot_data: null
  tip: tip
  task_axes: xy
  gravity: [0.0, 0.0, -9.81]
  package_dirs: {package_dirs}
  locked_joints: {}
actuators:
  L: [0.02, 0.02, 0.02]
  R: [2.0, 2.0, 2.0]
  K_E: [33.29134501506539, 8.399423426348678, 0.8306631899999999]
  K_N: [33.29134501506539, 8.399423426348678, 0.8306631899999999]
  voltage_limit: [153.16538006026155, 53.59769370539471, 23.32265276]
  rated_current: [5.0, 5.0, 5.0]
damping: [1.3871393756277246, 0.3499759760978616, 0.03461096625]
joint_limits: {stops: true, stop_frequency: 400.0}
controller:
  type: spid
  gains:
    k_p: 218.16200336798866
    K_v: [529141.6604984899, 102519.94369581585, 2968.0421597976665]
    K_I: [421.57371158424, 75.45905936183658, 12.299556321689245]
    Lambda: [1882.73715589387, 2037.9251589438443, 361.96941769725925]
    alpha: 53.21216416155064
    K_D: [20.0, 20.0, 20.0]
    L_1: [1.0, 1.0, 1.0]
    L_2: [3.3291345015065392, 0.8399423426348678, 0.083066319]
    L_L: [0.005, 0.005, 0.005]
    L_R: [0.5, 0.5, 0.5]
    L_E: [8.322836253766347, 2.0998558565871694, 0.20766579749999997]
    L_N: [8.322836253766347, 2.0998558565871694, 0.20766579749999997]
    allow_zero_integral: false
    Gamma: 5.251609787372793
  estimates:
    theta_J: {joint2.x: 0.4, joint3.x: 0.35, tip_joint.x: 0.3}
    L_hat: [0.02, 0.02, 0.02]
    R_hat: [2.0, 2.0, 2.0]
    K_E_hat: [33.29134501506539, 8.399423426348678, 0.8306631899999999]
    K_N_hat: [33.29134501506539, 8.399423426348678, 0.8306631899999999]
    K_N_prime_hat: [33.29134501506539, 8.399423426348678, 0.8306631899999999]
  bounds:
    theta_J_min: {joint2.x: 0.35000000000000003, joint3.x: 0.305, tip_joint.x: 0.26}
    theta_J_max: {joint2.x: 0.45, joint3.x: 0.39499999999999996, tip_joint.x: 0.33999999999999997}
    theta_K_min: 0.0008306631899999999
  saturation:
    name: linear_saturation
    params: {gamma: 0.045549037030566626, knee: 0.5}
  adapt: true
  limit_avoidance:
    width: [0.5, 0.5, 0.5]
    strength: [0.060664484969160166, 0.03725141173220503, 0.028047188226744818]
  torque_adaptation: paper
initial_state:
  q0: [1.032, 0.051, 1.716]
  X0: null
  ik_branch: null
  ik_seed: null
target: [0.1082, -0.7797]
horizon: 27.391532543932755
simulation: {mode: continuous, method: BDF, rtol: 1.0e-06, atol: 1.0e-06, sample_rate: 1000.0,
  output_rate: 1000.0, noise: null, camera: null, max_evaluations_per_second: 50000.0,
  max_wall_time: null, backend: auto, integrator: auto}
---
name: planar_3link_tip
description: regulate 'tip' of planar_3link to [0.3, 0.5] m; kinematic error 0.2,
  actuator error 0.3, seed 3; motors, damping and gains by the rules of rled_control.design.defaults
robot:
  urdf: {urdf}
  example_robot_data: null
  tip: tip
  task_axes: xy
  gravity: [0.0, 0.0, -9.81]
  package_dirs: {package_dirs}
  locked_joints: {}
actuators:
  L: [0.02, 0.02, 0.02]
  R: [2.0, 2.0, 2.0]
  K_E: [33.29134501506539, 8.399423426348678, 0.8306631899999999]
  K_N: [33.29134501506539, 8.399423426348678, 0.8306631899999999]
  voltage_limit: [153.16538006026155, 53.59769370539471, 23.32265276]
  rated_current: [5.0, 5.0, 5.0]
damping: [1.3871393756277246, 0.3499759760978616, 0.03461096625]
joint_limits: {stops: true, stop_frequency: 400.0}
controller:
  type: spid
  gains:
    k_p: 32.7420927508937
    K_v: [12259.845179731294, 3832.6020490282435, 287.9552596692055]
    K_I: [87.92980086548081, 23.169842599526607, 3.4272848891155023]
    Lambda: [209.1414695426239, 248.12007456882006, 126.02771683076496]
    alpha: 28.660085586882992
    K_D: [6.236445107575159, 6.689580034168636, 5.874173844317621]
    L_1: [1.0, 1.0, 1.0]
    L_2: [3.829248779995429, 1.0885812695774904, 0.09924433052716648]
    L_L: [0.003890711526394375, 0.004130195814022191, 0.0036990671364430894]
    L_R: [0.3862444863033977, 0.3927028984689367, 0.38099010714213943]
    L_E: [5.880582449175471, 1.6953602563770758, 0.2590178280711944]
    L_N: [9.573121949988572, 2.721453173943726, 0.2481108263179162]
    allow_zero_integral: false
    Gamma: 5.251609787372794
  estimates:
    theta_J: {joint2.x: 0.4720509786082559, joint3.x: 0.29462432873774713, tip_joint.x: 0.267176140732788}
    L_hat: [0.0155628461055775, 0.016520783256088765, 0.014796268545772357]
    R_hat: [1.5449779452135908, 1.5708115938757468, 1.5239604285685577]
    K_E_hat: [23.522329796701882, 6.781441025508303, 1.0360713122847776]
    K_N_hat: [38.29248779995429, 10.885812695774904, 0.9924433052716648]
    K_N_prime_hat: [38.29248779995429, 10.885812695774904, 0.9924433052716648]
  bounds:
    theta_J_min: {joint2.x: 0.31, joint3.x: 0.21462432873774714, tip_joint.x: 0.197176140732788}
    theta_J_max: {joint2.x: 0.5620509786082559, joint3.x: 0.42999999999999994, tip_joint.x: 0.37}
    theta_K_min: 0.000992443305271665
  saturation:
    name: linear_saturation
    params: {gamma: 0.11027465769849958, knee: 0.5}
  adapt: true
  limit_avoidance:
    width: [0.5, 0.5, 0.5]
    strength: [0.13232958923819935, 0.0874567387866024, 0.057010789115744996]
  torque_adaptation: paper
initial_state:
  q0: [0.10805919087379623, 1.0525001604236863, 1.6699545847235722]
  X0: null
  ik_branch: null
  ik_seed: null
target: [0.3, 0.5]
horizon: 11.778837066512901
simulation: {mode: sampled, method: BDF, rtol: 1.0e-06, atol: 1.0e-06, sample_rate: 1000.0,
  output_rate: 1000.0, noise: null, camera: null, max_evaluations_per_second: 50000.0,
  max_wall_time: null, backend: auto, integrator: auto}
