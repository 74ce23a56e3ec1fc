"""The compiled kernel's reference path (``kernel/reference_path.hpp``) against the oracle.

The kernel's controller step with a :class:`ReferencePath` (the moving set-point, its
feed-forward, the null-space term) must equal
:func:`~rled_control.controllers.spid.reference.spid_reference`, the law as its equations read,
at seeded random states before and after T*; after T* it must be the paper's law to the bit;
the sampled-data loop must advance the path's clock τ with the rest of the state.

Tolerance: :data:`TOLERANCE` relative to the larger of 1 and the oracle's largest magnitude.
The kernel and the oracle do the same operations in the same order except where NumPy does
not say its order: the matrix products (BLAS against the kernel's loops) and the null-space
solve (LAPACK's LU against Eigen's), each a few ulps (~1e-16 relative) on values of order
10^2-10^4 V (measured: at most 1.5e-15 relative); 1e-13 leaves room for their amplification
through İ_d's products and catches any wrong term (a term of the path is above 1e-6 of the
output at these states: the tests check that switching one off changes u by more).

:func:`PathController` is the real SP-ID controller rebuilt with a path
(``SPIDController(..., reference_path=...)``, τ last in step 1's head); the oracle, not the
controller's own step, is what the kernel is held against here (tests/test_reference_path_law.py
holds the step against the same oracle).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from rled_control import ArmModel
from rled_control.compiled import build, packing
from rled_control.compiled.describe import (
    LoopDescription,
    describe_arm,
    describe_plant,
    describe_spid,
)
from rled_control.compiled.layout import Dimensions
from rled_control.compiled.loop import FINISHED, CompiledLoop
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.reference_path import JointTrajectory, ReferencePath
from rled_control.controllers.parts.saturation import LinearSaturation
from rled_control.controllers.spid.law import SPIDController
from rled_control.controllers.spid.reference import spid_reference
from rled_control.controllers.spid.variants import rebuilt
from rled_control.design.from_arm import scenario_from_arm, start_configuration
from rled_control.errors import CompiledBackendUnavailableError, InvalidParameterError
from rled_control.kinematics import KinematicRegressor
from rled_control.measurement import Measurement
from rled_control.plant.rled_plant import RLEDPlant
from rled_control.simulation.sampled import rk4
from tests import spid_setup
from tests.arms import PAPER_URDF
from tests.browser import in_ci

#: Relative agreement of the kernel with the oracle (module docstring).
TOLERANCE = 1e-13
T_STAR = 1.5  # [s] the path's arrival


def PathController(base: SPIDController, path: ReferencePath) -> SPIDController:  # noqa: N802
    """``base`` rebuilt with a reference path (step 1 with the moving set-point, τ in its state)."""
    return rebuilt(base, base.target, base.gains, base.adapt, path)


@pytest.fixture(scope="module")
def kernel() -> Any:
    """The kernel's module, built or loaded (skipped without a toolchain, failed under CI)."""
    try:
        build.toolchain()
    except CompiledBackendUnavailableError as error:
        if in_ci():
            pytest.fail(f"the compiled kernel must be tested under CI: {error.reason}")
        pytest.skip(f"no toolchain for the compiled kernel: {error.reason}")
    module, _ = build.load_kernel()
    return module


def _paper(axes: str, *, full: bool) -> tuple[RLEDPlant, SPIDController, np.ndarray]:
    """The paper arm on task axes ``axes`` ("x": redundant, n = 2 > m = 1), and its q0.

    ``full``: a linear saturation, the barrier and the composite term on too.
    """
    arm = ArmModel.from_urdf(PAPER_URDF, tip="tip", task_axes=axes, gravity=(0.0, -9.81, 0.0))
    plant = RLEDPlant(arm, spid_setup.ACTUATORS, spid_setup.DAMPING)
    extra: dict[str, Any] = {}
    gains = spid_setup.gains()
    if full:
        gains = spid_setup.gains(Gamma=np.full(len(axes), 3.0))
        extra = {
            "saturation": LinearSaturation(gamma=0.2, knee=0.5),
            "limit_avoidance": LimitAvoidance(
                lower=np.array([-1.9, -2.4]),
                upper=np.array([2.0, 2.5]),
                width=np.array([0.3, 0.2]),
                strength=np.array([2.0, 3.0]),
            ),
        }
    controller = SPIDController(
        KinematicRegressor(arm),
        spid_setup.TARGET[: len(axes)],
        gains,
        spid_setup.estimates(1),
        spid_setup.BOUNDS,
        **extra,
    )
    return plant, controller, spid_setup.initial_joints()


def _panda() -> tuple[RLEDPlant, SPIDController, np.ndarray]:
    """The any-arm rule's Panda (n = 7 > m = 3: composite term, barrier, stops), and its q0."""
    arm = ArmModel.from_example_robot_data("panda", tip="panda_hand_tcp")
    q0 = start_configuration(arm)
    target = arm.position(np.clip(q0 + 0.25, arm.lower_limits, arm.upper_limits))
    resolved = scenario_from_arm(  # the builder's scenario without its own path
        arm, target, q0=q0, kinematic_error=0.2, actuator_error=0.3, seed=0, path=False
    ).resolve()
    controller = resolved.controller()
    assert isinstance(controller, SPIDController)
    return resolved.plant(), controller, q0


def _setup(name: str) -> tuple[RLEDPlant, SPIDController, np.ndarray]:
    if name == "panda":
        return _panda()
    axes, _, extent = name.partition("-")
    return _paper(axes, full=extent == "full")


def _path(
    q0: np.ndarray,
    theta_p: np.ndarray,
    feed_forward: bool,
    null_space_gain: float,
    rng: np.random.Generator,
) -> ReferencePath:
    """A 5-knot path from q0, moving at the interior knots, arriving at T*."""
    times = np.array([0.0, 0.3, 0.7, 1.1, T_STAR])
    steps = rng.normal(0.0, 0.3, (5, q0.size))
    steps[0] = 0.0
    positions = q0 + np.cumsum(steps, axis=0)
    velocities = rng.normal(0.0, 0.8, (5, q0.size))
    velocities[0] = velocities[-1] = 0.0
    return ReferencePath(
        JointTrajectory(times, positions, velocities), theta_p, feed_forward, null_space_gain
    )


def _loop(kernel: Any, plant: RLEDPlant, controller: Any) -> CompiledLoop:
    arm_integers, arm_floats = describe_arm(plant.arm)
    description = LoopDescription(
        arm_integers, arm_floats, describe_plant(plant), describe_spid(controller)
    )
    return CompiledLoop(kernel, description)


def _states(
    controller: PathController, q0: np.ndarray, rng: np.random.Generator, taus: list[float]
) -> Any:
    """(measurement, state) at seeded random states near q0, one per clock value in ``taus``."""
    state0 = controller.initial_state()
    n, m = controller.n, controller.m
    for tau in taus:
        q = q0 + rng.normal(0.0, 0.4, n)
        X = controller.target + rng.normal(0.0, 0.1, m)  # noqa: N806
        measurement = Measurement(X, q, rng.normal(0.0, 1.0, n), rng.normal(0.0, 1.0, n))
        state = state0 + 0.05 * rng.normal(size=state0.size) * (1.0 + np.abs(state0))
        state[3 * n + controller.l] = tau
        yield measurement, state


def _difference(got: np.ndarray, expected: np.ndarray) -> float:
    scale = max(1.0, float(np.max(np.abs(expected))))
    return float(np.max(np.abs(got - expected))) / scale


def test_a_path_packs_to_its_own_values() -> None:
    """The description carries the path: SPIDFloats' path fields at k knots, and k itself.

    Unpacked by the declaration at (n, m, l, k), each path field holds the path's values and
    the eighth integer is k; without a path k = 0, the knot fields are empty and the rest zero;
    a path for another number of joints is refused by name.
    """
    rng = np.random.default_rng(1)
    plant, base, q0 = _setup("x")
    theta_p = np.asarray(base.initial_estimates.theta_J, dtype=float) + 0.01
    path = _path(q0, theta_p, False, 2.5, rng)
    n, m, l = base.n, base.m, base.l  # noqa: E741
    described = describe_spid(PathController(base, path))
    knots = len(path.trajectory.times)
    assert described.integers.tolist()[7] == knots
    fields = packing.SPID_FLOATS.unpack(described.floats, Dimensions(n, m, l, knots))
    assert fields["path_feed_forward"].tolist() == [0.0]
    assert fields["path_null_space_gain"].tolist() == [2.5]
    assert np.array_equal(fields["path_theta_J"], theta_p)
    assert np.array_equal(fields["path_times"], path.trajectory.times)
    assert np.array_equal(fields["path_positions"], path.trajectory.positions.ravel())
    assert np.array_equal(fields["path_velocities"], path.trajectory.velocities.ravel())

    plain = describe_spid(base)
    assert plain.integers.tolist()[7] == 0
    fields = packing.SPID_FLOATS.unpack(plain.floats, Dimensions(n, m, l))
    assert fields["path_times"].size == fields["path_positions"].size == 0
    assert not np.any(fields["path_theta_J"]) and fields["path_feed_forward"].tolist() == [0.0]

    wrong = ReferencePath(JointTrajectory([0.0, 1.0], np.zeros((2, 3)), np.zeros((2, 3))), theta_p)
    with pytest.raises(InvalidParameterError, match="must have n = 2 joints"):
        PathController(base, wrong)


#: clock values: the start, inside segments, on an interior knot, at T*, after T*
TAUS = [0.0, 0.05, 0.3, 0.52, 0.93, 1.37, T_STAR - 1e-9, T_STAR, T_STAR + 0.4, 10.0]


@pytest.mark.parametrize(
    ("setup", "feed_forward", "null_space_gain"),
    [
        ("xy", True, 0.0),
        ("xy-full", False, 0.0),
        ("xy-full", True, 0.0),
        ("x", True, 2.5),  # redundant (n = 2 > m = 1): the null-space term acts before T*
        ("x-full", False, 2.5),
        ("panda", True, 4.0),  # n = 7 > m = 3: the projector's solve is a 3 x 3 one
        ("panda", False, 4.0),
    ],
)
def test_the_kernel_step_with_a_path_equals_the_oracle(
    kernel: Any, setup: str, feed_forward: bool, null_space_gain: float
) -> None:
    """With a path, the kernel's u, ξ̇ (τ̇ = 1 among it), I_d, İ_d equal spid_reference.

    At seeded random states with τ before, at and after T*, feed-forward on and off, the
    null-space term on a redundant arm, with and without the saturation, barrier and
    composite term; and each term of the path is exercised (switching it off changes u).
    """
    rng = np.random.default_rng(18)
    plant, base, q0 = _setup(setup)
    theta_p = np.asarray(base.initial_estimates.theta_J, dtype=float)
    path = _path(q0, theta_p, feed_forward, null_space_gain, rng)
    controller = PathController(base, path)
    loop = _loop(kernel, plant, controller)
    assert loop.controller_size == base.state_size + 1
    worst = 0.0
    for measurement, state in _states(controller, q0, rng, TAUS):
        expected = spid_reference(controller, measurement, state)
        got = loop.step(measurement, state)
        assert got.state_derivative[3 * base.n + base.l] == 1.0  # τ̇
        for name in ("voltage", "state_derivative", "desired_current", "desired_current_rate"):
            difference = _difference(getattr(got, name), getattr(expected, name))
            assert difference <= TOLERANCE, (name, state[3 * base.n + base.l], difference)
            worst = max(worst, difference)
    # the terms are there: before T*, flipping φ or dropping k_N changes u
    measurement, state = next(_states(controller, q0, rng, [0.52]))
    with_path = loop.step(measurement, state).voltage
    switched = [ReferencePath(path.trajectory, path.theta_J, not feed_forward, null_space_gain)]
    if null_space_gain > 0.0:
        switched.append(ReferencePath(path.trajectory, path.theta_J, feed_forward, 0.0))
    for other in switched:
        voltage = _loop(kernel, plant, PathController(base, other)).step(measurement, state).voltage
        assert _difference(voltage, with_path) > 1e-6


@pytest.mark.parametrize("setup", ["xy-full", "x-full", "panda"])
def test_after_the_arrival_the_kernel_is_the_paper_law_to_the_bit(kernel: Any, setup: str) -> None:
    """For τ ≥ T* the kernel with a path computes what it computes without one, bit for bit.

    X_r = X_d, Ẋ_r = 0, q̇_p = 0 and c = 0 exactly there (every output but τ̇ identical).
    """
    rng = np.random.default_rng(5)
    plant, base, q0 = _setup(setup)
    theta_p = np.asarray(base.initial_estimates.theta_J, dtype=float)
    controller = PathController(base, _path(q0, theta_p, True, 2.5, rng))
    with_path = _loop(kernel, plant, controller)
    without = _loop(kernel, plant, base)
    head = 3 * base.n + base.l
    taus = [T_STAR, T_STAR + 1e-12, 3.0, 100.0]
    for measurement, state in _states(controller, q0, rng, taus):
        got = with_path.step(measurement, state)
        paper = without.step(measurement, np.delete(state, head))
        assert np.array_equal(got.voltage, paper.voltage)
        assert np.array_equal(np.delete(got.state_derivative, head), paper.state_derivative)
        assert np.array_equal(got.desired_current_rate, paper.desired_current_rate)


def test_the_sampled_loop_runs_the_path_and_advances_its_clock(kernel: Any) -> None:
    """The kernel's sampled-data loop with a path equals the same loop around the oracle.

    1.8 s at 1 kHz, through T* = 1.5 s, on the redundant arm with the null-space term: the
    recorded plant and controller states equal those of a Python loop of spid_reference, the
    plant's RK4 and the controller's update (module docstring's tolerance, amplified by the
    closed loop over 1800 samples: 1e-9), and τ is the sample's time.
    """
    rng = np.random.default_rng(7)
    plant, base, q0 = _setup("x")
    theta_p = np.asarray(base.initial_estimates.theta_J, dtype=float)
    controller = PathController(base, _path(q0, theta_p, True, 2.5, rng))
    loop = _loop(kernel, plant, controller)
    count, period, substeps = 1800, 1e-3, 2
    horizon = count * period
    xp0 = np.concatenate((q0, np.zeros(2 * plant.n)))
    xc0 = controller.initial_state()
    size = plant.state_size + xc0.size
    records = (
        np.empty(count + 1),
        np.empty((count + 1, size)),
        np.empty((count + 1, plant.m)),
        np.empty((count + 1, plant.n)),
        np.empty((count + 1, plant.n)),
    )
    xp, xc = xp0.copy(), xc0.copy()
    stretch = loop.sampled(
        xp, xc, 0, count, count=count, period=period, horizon=horizon, substeps=substeps,
        stride=1, noise=None, position_std=0.0, velocity_std=0.0, max_state=1e9,
        max_joint_velocity=1e9, records=records, recorded=0,
    )  # fmt: skip
    assert stretch.status == FINISHED and stretch.recorded == count + 1
    times, states = records[0], records[1]
    tau = states[:, plant.state_size + 3 * base.n + base.l]
    assert np.allclose(tau, times, rtol=0.0, atol=1e-12)

    xp, xc = xp0.copy(), xc0.copy()
    worst = 0.0
    for k in range(count + 1):
        t = min(k * period, horizon)
        row = np.concatenate((xp, xc))
        worst = max(worst, _difference(states[k], row))
        if k == count:
            break
        out = spid_reference(controller, plant.measure(xp), xc)
        dt = min(period, horizon - t)
        h = dt / substeps
        for j in range(substeps):
            xp = rk4(plant.derivative, t + j * h, xp, out.voltage, h)
        xc = controller.advance(xc, out.state_derivative, dt)
    assert worst <= 1e-9, worst


def test_the_continuous_right_hand_side_runs_the_path(kernel: Any) -> None:
    """The kernel's closed-loop derivative with a path is the plant's under the oracle's u.

    At seeded plant and controller states before and after T* on the Panda: the plant part
    equals the plant's derivative under spid_reference's voltage, the controller part its
    state derivative (τ̇ = 1 among it), to the module's tolerance.
    """
    rng = np.random.default_rng(11)
    plant, base, q0 = _setup("panda")
    theta_p = np.asarray(base.initial_estimates.theta_J, dtype=float)
    controller = PathController(base, _path(q0, theta_p, True, 4.0, rng))
    loop = _loop(kernel, plant, controller)
    for measurement, state in _states(controller, q0, rng, [0.2, 0.8, T_STAR + 0.1]):
        xp = np.concatenate((measurement.q, measurement.qd, measurement.I))
        expected = spid_reference(controller, plant.measure(xp), state)
        voltage = plant.actuators.clip_voltage(expected.voltage)
        dx = np.empty(loop.size)
        assert loop.rhs(0.0, np.concatenate((xp, state)), dx)
        split = plant.state_size
        assert _difference(dx[:split], plant.derivative(0.0, xp, voltage)) <= TOLERANCE
        assert _difference(dx[split:], expected.state_derivative) <= TOLERANCE
