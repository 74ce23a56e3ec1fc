r"""A complete scenario from an arm and a target, without a config file.

:func:`scenario_from_arm` (``rled_control.scenario_from_arm``) fills in what
the user did not give by the documented rules of :mod:`rled_control.design.defaults` (motors, gains,
damping, the threshold γ of the default ``linear_saturation``, which limits the
joint-velocity reference, and two extensions of the paper's law: the joint-limit barrier and
the composite kinematic term's Γ) and :mod:`rled_control.design.uncertainty` (initial estimates and
bounds), and picks the start configuration by the rule of :func:`start_configuration`; the
continuous-time solver runs at :data:`SOLVER_RTOL`. The result is an ordinary
:class:`~rled_control.scenario.Scenario`, built section by section from typed objects
(:class:`~rled_control.controllers.spid.config.SPIDConfig` from the
:class:`~rled_control.controllers.spid.law.SPIDGains`, ``SPIDEstimates`` and ``SPIDBounds`` the
rules produce): ``scenario.to_yaml()`` writes it out so the run can be repeated exactly with
``rled-control run``. This module imports the scenario package and the scenario package never
imports it, but for the deprecated :meth:`Scenario.from_arm
<rled_control.scenario.Scenario.from_arm>` (a function-level import, when called).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from rled_control.arm.derived import DerivedCache, content_key, mesh_stamps
from rled_control.arm.model import ArmModel
from rled_control.controllers.parts.saturation import LinearSaturation
from rled_control.controllers.spid.law import SPIDBounds, SPIDEstimates
from rled_control.design.motors import RATED_CURRENT, default_actuators, default_damping
from rled_control.design.reference_limits import SATURATION_KNEE
from rled_control.design.spid_rules import DefaultGains, default_gains
from rled_control.design.uncertainty import draw_estimates
from rled_control.design.velocity_shaping import velocity_shaping_config
from rled_control.design.workspace import check_tip_moves
from rled_control.errors import ConfigError, InvalidParameterError, StartCollisionWarning
from rled_control.integration.settings import MODES
from rled_control.plant.actuators import Actuators
from rled_control.scenario import (
    ActuatorsConfig,
    BoundsConfig,
    EstimatesConfig,
    GainsConfig,
    InitialStateConfig,
    LimitAvoidanceConfig,
    RobotConfig,
    SaturationConfig,
    Scenario,
    SimulationConfig,
    SPIDConfig,
    controller_type,
    scenario_for,
)
from rled_control.scenario.resolution import out_of_reach

#: Number of seeded configurations :func:`start_configuration` chooses from.
START_SAMPLE_COUNT = 256
#: The start candidates of each arm content (collision mesh files, seed) found in this
#: process (:mod:`rled_control.arm.derived`); :func:`start_candidates` returns copies.
START_CANDIDATES: DerivedCache[np.ndarray] = DerivedCache()
#: Colliding pairs a :class:`StartCollisionWarning` names, most frequent first.
START_COLLISION_PAIRS_SHOWN = 4
#: Least distance of the default start from each joint limit, per unit of the range [-].
START_LIMIT_MARGIN = 0.2
#: The default start is the first of this many best-conditioned candidates whose believed
#: flow reaches the target.
START_CHOICES = 8
#: Continuous-time solver of a run built from an arm. The default rules' loops span 1 to
#: ~10³ 1/s (the current loop, the joint stops), a stiff system: LSODA's automatic switch
#: between its explicit and implicit methods can stay explicit there and take 10-40× more
#: steps (an iiwa run: 165,088 right-hand sides against BDF's 4,080, same trajectory).
SOLVER_METHOD = "BDF"
#: Relative tolerance of the continuous-time solver [-]. The Scenario default 1e-8
#: changes no result at the 1 mm scale and can make LSODA crawl (a z1 run did not finish in
#: 5 min) where the projection (14) switches the adaptation rate.
SOLVER_RTOL = 1e-6
#: Absolute tolerance of the continuous-time solver [rad, m, A, ...]: 1000× below the 1 mm
#: the runs are judged on; it halves the wall time against 1e-8 with the same errors.
SOLVER_ATOL = 1e-6
#: Controller rate of a sampled-data run built from an arm [Hz].
SAMPLE_RATE = 1000.0  # [Hz]
#: Shortest default horizon of a run built from an arm [s].
DEFAULT_HORIZON = 10.0
#: The default horizon is this times the rule's predicted settling time, if longer [-] ...
#: (the prediction reads the believed model at its goal; the real arm, with its motor and
#: kinematic errors and the goal its own flow finds, took up to 2.5 times as long on the
#: generalisation benchmark's arms: ``benchmarks/README.md``)
HORIZON_MARGIN = 2.5
#: ... and at most this [s].
LONGEST_DEFAULT_HORIZON = 60.0


def default_horizon(predicted_settling_time: float) -> float:
    """The default horizon [s]: max(10 s, 2.5 × the predicted settling time), at most 60 s.

    The prediction is
    :attr:`rled_control.design.spid_rules.DefaultGains.predicted_settling_time`: the saturated
    approach plus the design model's slowest mode from the linear zone to 1 mm.
    A move in a well-conditioned part of the workspace is predicted to settle in a few
    seconds and gets 10 s; a target near a singularity, or one the damping limits to a slow
    outer rate, gets the time its slowest mode needs.
    """
    if not np.isfinite(predicted_settling_time):
        return LONGEST_DEFAULT_HORIZON
    wanted = HORIZON_MARGIN * float(predicted_settling_time)
    return float(min(LONGEST_DEFAULT_HORIZON, max(DEFAULT_HORIZON, wanted)))


def path_horizon(end_time: float, gains: DefaultGains) -> float:
    """T* + :func:`default_horizon` of the rules' prediction [s] (path_rules, "The horizon")."""
    return float(end_time + default_horizon(gains.predicted_settling_time))


def manipulability(arm: ArmModel, q: np.ndarray) -> float:
    """Yoshikawa's measure sqrt(det(J Jᵀ)) of the task Jacobian at q."""
    jacobian = arm.jacobian(q)
    return float(np.sqrt(max(np.linalg.det(jacobian @ jacobian.T), 0.0)))


def start_candidates(arm: ArmModel, seed: int = 0) -> np.ndarray:
    """Well-conditioned collision-free configurations, best first, (k, n).

    The sample has :data:`START_SAMPLE_COUNT` configurations drawn uniformly inside the joint
    limits (±π where there are none), at least :data:`START_LIMIT_MARGIN` of each range away
    from its limits (outside the joint-limit barrier's zones of
    :func:`rled_control.design.reference_limits.default_limit_avoidance`); configurations where two
    non-adjacent links collide are left out (:mod:`rled_control.arm.collision`, when the URDF
    has collision geometry; pairs whose geometry overlaps almost everywhere do not count).
    When none of the sample is free, all of it is kept and a :class:`StartCollisionWarning`
    names the pairs that collide most often.
    The rest are sorted by their smallest singular value σ_min(J), the distance to the nearest
    singularity, largest first. The result is kept per process for the arm's content, mesh
    files and seed (:data:`START_CANDIDATES`), and a copy returned.
    """
    # the same arm content, mesh files and seed: the candidates found in this process before
    key = (
        content_key(arm),
        mesh_stamps(arm, "collision"),
        int(seed),
        START_SAMPLE_COUNT,
        START_LIMIT_MARGIN,
    )
    found = START_CANDIDATES.lookup(key)
    if found is None:
        found, all_colliding = _sample_start_candidates(arm, seed)
        if not all_colliding:  # that case warns: sampled (and warned) again on every call
            START_CANDIDATES.store(key, found)
    return np.array(found)


def _sample_start_candidates(arm: ArmModel, seed: int) -> tuple[np.ndarray, bool]:
    """:func:`start_candidates` on its seeded sample, and whether all of it collides."""
    from rled_control.arm.collision import CollisionCheckUnavailableError, SelfCollisionChecker

    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    margin = START_LIMIT_MARGIN * (upper - lower)
    rng = np.random.default_rng(seed)
    sample = rng.uniform(lower + margin, upper - margin, size=(START_SAMPLE_COUNT, arm.n))
    checker = SelfCollisionChecker(arm, ignore_always_colliding=True)
    try:
        free = checker.collision_free(sample)
    except CollisionCheckUnavailableError:
        free = np.ones(len(sample), dtype=bool)
    all_colliding = not np.any(free)
    if all_colliding:
        _warn_start_collision(checker, sample, given=False)
    else:
        sample = sample[free]
    scores = np.array([np.linalg.svd(arm.jacobian(q), compute_uv=False)[-1] for q in sample])
    return np.asarray(sample[np.argsort(-scores, kind="stable")]), all_colliding


def _warn_start_collision(checker: Any, configurations: np.ndarray, given: bool) -> None:
    """Warn (:class:`StartCollisionWarning`) with the pairs colliding most often."""
    counts: dict[tuple[str, str], int] = {}
    for q in configurations:
        for pair in checker.in_collision(q):
            counts[pair] = counts.get(pair, 0) + 1
    if not counts:
        return
    common = sorted(counts.items(), key=lambda item: -item[1])[:START_COLLISION_PAIRS_SHOWN]
    pairs = [(pair, count / len(configurations)) for pair, count in common]
    warnings.warn(
        StartCollisionWarning(given, configurations[0], pairs, len(configurations)),
        stacklevel=3,
    )


def _check_given_start(arm: ArmModel, q0: np.ndarray) -> None:
    """Warn when the user's start is in self-collision (it is simulated as given)."""
    from rled_control.arm.collision import CollisionCheckUnavailableError, SelfCollisionChecker

    checker = SelfCollisionChecker(arm, ignore_always_colliding=True)
    try:
        _warn_start_collision(checker, q0[np.newaxis, :], given=True)
    except CollisionCheckUnavailableError:
        return


def start_configuration(arm: ArmModel, seed: int = 0) -> np.ndarray:
    """The best-conditioned collision-free configuration of :func:`start_candidates`.

    A home pose independent of the target; :func:`scenario_from_arm` starts there unless the
    believed flow from it is held short of the target (:mod:`rled_control.design.flow`), and then
    from the next of the first :data:`START_CHOICES` candidates whose flow is not.
    """
    return np.asarray(start_candidates(arm, seed)[0])


def _plan(
    arm: ArmModel,
    regressor: Any,
    theta: np.ndarray,
    start: np.ndarray,
    target: np.ndarray,
    seed: int,
    budget: float | None,
    allow_start_collision: bool,
    bounds: tuple[np.ndarray, np.ndarray],
) -> Any:
    """The path (:func:`rled_control.design.path_rules.plan_scenario_path`) in the rules' zones.

    A target the believed arm's reach is short of is planned to the closest goal when the
    shortfall is within :func:`~rled_control.design.path_planning.goal.kinematic_reach_bound`
    of the θ̂_J bounds ``bounds`` (what a θ inside them can move the tip by).
    """
    from rled_control.design.path_planning import PLANNING_BUDGET
    from rled_control.design.path_planning.goal import kinematic_reach_bound
    from rled_control.design.path_rules import plan_scenario_path, rule_zones

    return plan_scenario_path(
        arm,
        regressor,
        theta,
        start,
        target,
        rule_zones(arm),
        budget=PLANNING_BUDGET if budget is None else float(budget),
        seed=seed,
        allow_start_collision=allow_start_collision,
        reach_bound=kinematic_reach_bound(theta, bounds[0], bounds[1]),
    )


def _floats(values: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(values, dtype=float).ravel())


def scenario_from_arm(
    arm: ArmModel,
    target: Sequence[float],
    *,
    q0: Sequence[float] | None = None,
    kinematic_error: float = 0.0,
    actuator_error: float = 0.0,
    seed: int = 0,
    actuators: Actuators | None = None,
    damping: Sequence[float] | None = None,
    horizon: float | None = None,
    mode: str = "continuous",
    composite: bool = True,
    name: str | None = None,
    example_robot_data: str | None = None,
    controller: str = "spid",
    path: bool = True,
    allow_start_collision: bool = False,
    planning_budget: float | None = None,
    velocity_shaping: bool = False,
) -> Scenario:
    """Build a scenario that regulates ``arm``'s tip to ``target`` with default rules.

    Args:
        arm: the true arm (its URDF is what the scenario names).
        target: X_d, one value per task axis.  # [m]
        q0: start joint positions; by default :func:`start_configuration`.  # [rad] or [m]
        kinematic_error: relative error of the initial θ̂_J (0.2 for ±20 %).
        actuator_error: relative error of the initial L̂, R̂, K̂_E, K̂_N.
        seed: seed of the drawn estimates.
        actuators: the true motors; by default
            :func:`rled_control.design.motors.default_actuators`.
        damping: the true damping B (n,); by default
            :func:`rled_control.design.motors.default_damping`.  # [N·m·s/rad]
        horizon: simulated duration; by default :func:`default_horizon` of the rule's
            predicted settling time.  # [s]
        mode: ``continuous`` or ``sampled`` (1 kHz).
        composite: add the composite kinematic term (an extension of the paper's law; Γ by
            :func:`rled_control.design.composite.composite_gain`), so that the believed tip
            h(q, θ̂_J) converges onto the measured one; ``False``: Γ = 0, law (12) as in the
            paper.
        name: a name for the scenario.
        example_robot_data: the robot's example-robot-data name, when it is one (the scenario
            then names the robot rather than the file).
        controller: the registered controller type; SP-ID's section is built by the rules,
            and another type's from it by that type's rule
            (:func:`rled_control.scenario.scenario_for`): the same motors, damping, start,
            target and initial estimates.
        path: plan the moving set-point's joint path on the believed model
            (:mod:`rled_control.design.path_rules`: the planner, the null-space gain, the
            horizon T* + the regulation's, zones narrowed for a goal inside one) and write it
            as ``controller.reference_path``; the start is then the first of
            :func:`start_candidates` (no search by believed flow). ``False``: no path, the
            start searched by believed flow (the builder before the path, to the bit).
        allow_start_collision: with a path, plan from a given q0 in self-collision (its pairs
            left unchecked) rather than refuse it.
        planning_budget: the planner's RRT-Connect budget; by default
            :data:`~rled_control.design.path_planning.PLANNING_BUDGET`.  # [s]
        velocity_shaping: add the metric-shaped velocity reference (DESIGN.md section 13,
            an extension: its rules in :mod:`rled_control.design.velocity_shaping`, scaled at
            the planned goal, or at the start without a path); off by default.

    Raises:
        InvalidParameterError: a target of the wrong length, or a relative error outside [0, 1).
        MissingInertiaError: a moving link without mass (the rules need the inertias).
        StationaryTipError: the tip does not move along the task axes anywhere on a seeded
            workspace sample (J = 0: e.g. a tip on the joint axis); no controller can move it
            and the gain rules divide by σ_max(J).
        ConfigError: the target is out of reach (on the true model: first with a path, else
            when resolved).
        PathPlanningError: with a path, the planner's refusal (its ``reason`` and
            ``blocker``), before anything is simulated.
        StartInCollisionError: with a path, a given q0 in self-collision without
            ``allow_start_collision``.
    """
    from rled_control.kinematics import KinematicRegressor

    controller_type(controller)  # an unknown name fails before any work
    target_vector = np.asarray(target, dtype=float)
    if target_vector.shape != (arm.m,):
        raise InvalidParameterError(
            "target",
            np.atleast_1d(target_vector).tolist(),
            f"give {arm.m} values, one per task axis '{arm.task_axes}'",
        )
    if mode not in MODES:
        raise InvalidParameterError("mode", mode, f"must be one of {list(MODES)}")
    arm.check_inertias()  # the default rules divide by the inertias
    if path:  # out of the true reach is that, not a failed plan (the resolution checks it too)
        unreachable = out_of_reach(arm, target_vector)
        if unreachable is not None:
            raise ConfigError("target", unreachable)
    check_tip_moves(arm, None if q0 is None else np.asarray(q0, dtype=float))  # ... and by σ_max(J)
    true_actuators = actuators if actuators is not None else default_actuators(arm)
    true_damping = np.asarray(damping, dtype=float) if damping is not None else default_damping(arm)
    regressor = KinematicRegressor(arm)
    drawn = draw_estimates(
        regressor.theta_nominal, true_actuators, kinematic_error, actuator_error, seed
    )
    rating = true_actuators.rated_current

    def rules(start: np.ndarray) -> DefaultGains:
        return default_gains(
            arm,
            regressor=regressor,
            theta_J=drawn.theta_J,
            start=start,
            target=target_vector,
            inductance=drawn.inductance,
            resistance=drawn.resistance,
            back_emf=drawn.back_emf,
            torque_constant=drawn.torque_constant,
            sample_rate=SAMPLE_RATE if mode == "sampled" else None,
            rated_current=rating if rating is not None else RATED_CURRENT,
            composite=composite,
        )

    def plan(start: np.ndarray, allow_collision: bool) -> Any:
        return _plan(
            arm,
            regressor,
            drawn.theta_J,
            start,
            target_vector,
            seed,
            planning_budget,
            allow_collision,
            (drawn.theta_J_min, drawn.theta_J_max),
        )

    planned = None
    if q0 is not None:
        start = np.asarray(q0, dtype=float)
        if not path or allow_start_collision:  # with a path the planner refuses it instead
            _check_given_start(arm, start)
        if path:  # planned (or refused) before the rules run
            planned = plan(start, allow_start_collision)
        gains = rules(start)
    elif path:  # the path leads around what held the believed flow: the home pose
        start = start_candidates(arm)[0]
        # a default start collides only when no sampled one is free (warned about then)
        planned = plan(start, True)
        gains = rules(start)
    else:
        # the home pose, unless the believed flow from it is held short of the target
        candidates = start_candidates(arm)[:START_CHOICES]
        start, gains = candidates[0], rules(candidates[0])
        for candidate in candidates[1:]:
            if gains.flow_reaches_target:
                break
            other = rules(candidate)
            if other.flow_reaches_target:
                start, gains = candidate, other
    names = tuple(regressor.names)
    # the scenario names the robot when it is an example-robot-data one, else its file
    source: dict[str, Any] = (
        {"example_robot_data": example_robot_data}
        if example_robot_data is not None
        else {"urdf": arm.urdf_path, "package_dirs": tuple(arm.package_dirs)}
    )
    robot = RobotConfig(
        tip=arm.tip,
        task_axes=arm.task_axes,
        gravity=_floats(arm.gravity),
        locked_joints={k: float(v) for k, v in arm.locked_joints.items()},
        **source,
    )
    limit = true_actuators.voltage_limit
    estimates = SPIDEstimates(
        theta_J=drawn.theta_J,
        theta_K=drawn.torque_constant,
        theta_L=drawn.inductance,
        theta_R=drawn.resistance,
        theta_KE=drawn.back_emf,
        theta_KN_prime=drawn.torque_constant,
    )
    bounds = SPIDBounds(
        drawn.theta_J_min, drawn.theta_J_max, 1e-3 * float(np.min(drawn.torque_constant))
    )
    saturation = LinearSaturation(gamma=gains.gamma, knee=SATURATION_KNEE)
    barrier, reference_path, path_time = gains.limit_avoidance, None, None
    if planned is not None:
        from rled_control.design.path_rules import path_section

        barrier, reference_path = path_section(arm, regressor, drawn.theta_J, planned, gains)
        path_time = path_horizon(planned.plan.end_time, gains)
    shaping = None
    if velocity_shaping:
        goal = start if planned is None else planned.plan.goal
        shaping = velocity_shaping_config(arm, regressor, drawn.theta_J, goal)
    if horizon is not None:
        run_horizon = float(horizon)
    elif path_time is not None:
        run_horizon = path_time
    else:
        run_horizon = default_horizon(gains.predicted_settling_time)
    scenario = Scenario(
        name=name or f"{arm.urdf.robot_name}_{arm.tip}",
        description=(
            f"regulate '{arm.tip}' of {arm.urdf.robot_name} to {target_vector.tolist()} m; "
            f"kinematic error {kinematic_error:g}, actuator error {actuator_error:g}, "
            f"seed {seed}; motors, damping and gains by the rules of rled_control.design.defaults"
            + ("" if composite else "; composite kinematic term off (Gamma = 0)")
        ),
        robot=robot,
        actuators=ActuatorsConfig(
            L=_floats(true_actuators.inductance),
            R=_floats(true_actuators.resistance),
            K_E=_floats(true_actuators.back_emf),
            K_N=_floats(true_actuators.torque_constant),
            voltage_limit=_floats(limit) if limit is not None else None,
            rated_current=_floats(rating) if rating is not None else None,
        ),
        damping=_floats(true_damping),
        controller=SPIDConfig(
            gains=GainsConfig.from_gains(gains.gains),
            estimates=EstimatesConfig.from_estimates(estimates, names),
            bounds=BoundsConfig.from_bounds(bounds, names),
            saturation=SaturationConfig.from_function(saturation),
            limit_avoidance=(
                None
                if barrier is None
                else LimitAvoidanceConfig(
                    width=_floats(barrier.width), strength=_floats(barrier.strength)
                )
            ),
            reference_path=reference_path,
            velocity_shaping=shaping,
        ),
        initial_state=InitialStateConfig(q0=_floats(start)),
        target=_floats(target_vector),
        horizon=run_horizon,
        simulation=SimulationConfig.model_validate(
            {
                "mode": mode,
                "method": SOLVER_METHOD,
                "rtol": SOLVER_RTOL,
                "atol": SOLVER_ATOL,
                "sample_rate": SAMPLE_RATE,
            }
        ),
    )
    return scenario if controller == "spid" else scenario_for(scenario, controller)
