"""The moving set-point of step 1 (a reference path, issue 18 item 2) in the SP-ID law.

The optimised step and the batch form must give what the plain oracle gives
(:func:`~rled_control.controllers.spid.reference.spid_reference`, through
:func:`~rled_control.controllers.desired_current.reference.desired_current_reference` with
its ``tau``) before and after T*, with the feed-forward on and off and the null-space term on
a redundant arm (the Panda, n = 7 > m = 3); from T* on the law with a path must be the law
without one to the bit; a closed loop on a planar 3-link arm with a hand-built straight-line
path must reach X_d and follow X_r(t), and its scenario and record must carry the section so
the run repeats exactly.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from rled_control import ArmModel
from rled_control.compiled.describe import describe_spid
from rled_control.controllers import SPIDController
from rled_control.controllers.parts.reference_path import JointTrajectory, ReferencePath
from rled_control.controllers.spid.reference import spid_reference
from rled_control.design.from_arm import scenario_from_arm
from rled_control.plant.rled_plant import Measurement
from rled_control.scenario import Scenario, simulate
from tests.test_spid import Rig, random_samples, rig

T_STAR = 2.0  # [s]
OUTPUTS = ("voltage", "state_derivative", "desired_current", "desired_current_rate", "error", "y")


def quintic_knots(q0: np.ndarray, q1: np.ndarray, duration: float, count: int = 9) -> dict:
    """A rest-to-rest quintic q0 → q1 sampled into Hermite knots (times, positions, rates)."""
    u = np.linspace(0.0, 1.0, count)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    rate = (30 * u**2 - 60 * u**3 + 30 * u**4) / duration
    return {
        "times": (u * duration).tolist(),
        "positions": (q0 + np.outer(s, q1 - q0)).tolist(),
        "velocities": np.outer(rate, q1 - q0).tolist(),
    }


def _path(r: Rig, feed_forward: bool = True, null_space_gain: float = 0.0) -> ReferencePath:
    n = r.arm.n
    knots = quintic_knots(np.full(n, -0.4), np.full(n, 0.6), T_STAR)
    return ReferencePath(
        JointTrajectory.from_dict(knots), r.estimates.theta_J, feed_forward, null_space_gain
    )


def _samples(
    r: Rig, controller: SPIDController, taus: np.ndarray
) -> tuple[list[Measurement], np.ndarray]:
    """Seeded measurements and controller states whose clock is ``taus``."""
    samples = list(random_samples(r, controller, len(taus), seed=5))
    states = np.array([xc for _, _, xc in samples])
    clock = controller.desired_current_law.slices.tau
    assert clock is not None
    states[:, clock.start] = taus
    return [m for _, m, _ in samples], states


def _batch(controller: SPIDController, measurements: list[Measurement], states: np.ndarray) -> Any:
    return controller.evaluate_many(
        *(np.array([getattr(m, f) for m in measurements]) for f in ("X", "q", "qd", "I")), states
    )


#: τ before T* (inside a segment and on a knot) and after it (exactly T*, later).
TAUS = np.array([0.0, 0.37, 0.5, 1.1, 1.93, T_STAR, 2.4, 7.0])


@pytest.mark.parametrize(
    ("name", "feed_forward", "null_space_gain"),
    [("paper", True, 0.0), ("paper", False, 0.0), ("panda", True, 4.0), ("panda", False, 4.0)],
)
@pytest.mark.parametrize("adapt", [True, False])
def test_step_and_batch_equal_the_oracle(
    name: str, feed_forward: bool, null_space_gain: float, adapt: bool
) -> None:
    """step() and evaluate_many() give spid_reference's outputs, to round-off, at every τ."""
    r = rig(name)
    controller = r.controller(adapt=adapt, reference_path=_path(r, feed_forward, null_space_gain))
    assert controller.state_size == 7 * r.arm.n + r.regressor.l + 1
    measurements, states = _samples(r, controller, TAUS)
    batch = _batch(controller, measurements, states)
    for i, measurement in enumerate(measurements):
        expected = spid_reference(controller, measurement, states[i])
        row = type(batch)(*(value[i] for value in batch))
        for got, form in ((controller.step(measurement, states[i]), "step"), (row, "batch")):
            for field in OUTPUTS:
                np.testing.assert_allclose(
                    getattr(got, field),
                    getattr(expected, field),
                    rtol=1e-10,
                    atol=1e-9,
                    err_msg=f"{field} ({form} {i}, τ = {TAUS[i]})",
                )
    if null_space_gain > 0.0:  # the null-space term acts before T* (n > m)
        plain = r.controller(adapt=adapt, reference_path=_path(r, feed_forward, 0.0))
        y_with = controller.step(measurements[1], states[1]).y
        assert not np.allclose(y_with, plain.step(measurements[1], states[1]).y)


def test_desired_current_rate_is_the_derivative_along_the_clock() -> None:
    """İ_d of the step is dI_d/dt along (q̇, Ĵq̇, ξ̇) with τ̇ = 1: a central difference.

    Checks the moving set-point's rate terms (Ẋ_r in ê̇, the clock's rate) by another
    algorithm than the formula: I_d differenced along the believed flow.
    """
    r = rig("panda")
    controller = r.controller(reference_path=_path(r, True, 4.0))
    measurements, states = _samples(r, controller, np.array([0.37, 1.1, 1.6]))
    h = 1e-6
    for measurement, state in zip(measurements, states, strict=True):
        out = controller.step(measurement, state)
        theta_J = controller.unpack_state(state).theta_J
        velocity = r.regressor.jacobian(measurement.q, theta_J) @ measurement.qd
        currents = []
        for sign in (1.0, -1.0):
            moved = Measurement(
                X=measurement.X + sign * h * velocity,
                q=measurement.q + sign * h * measurement.qd,
                qd=measurement.qd,
                I=measurement.I,
            )
            currents.append(
                controller.step(moved, state + sign * h * out.state_derivative).desired_current
            )
        numeric = (currents[0] - currents[1]) / (2 * h)
        np.testing.assert_allclose(out.desired_current_rate, numeric, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("name", ["paper", "panda"])
@pytest.mark.parametrize("adapt", [True, False])
def test_from_T_star_on_the_law_is_the_paper_law_to_the_bit(name: str, adapt: bool) -> None:
    """For τ ≥ T*, step and batch with a path equal the path-less law's outputs bit for bit.

    The state of the law with a path is the path-less state with τ inserted after θ̂_K; its
    rate there is 1. Before T* the two differ (the comparison is not vacuous).
    """
    r = rig(name)
    with_path = r.controller(adapt=adapt, reference_path=_path(r, True, 4.0))
    without = r.controller(adapt=adapt)
    clock = with_path.desired_current_law.slices.tau
    assert clock is not None and clock.start == 3 * r.arm.n + r.regressor.l
    measurements, states = _samples(r, with_path, TAUS)
    plain_states = np.delete(states, clock.start, axis=1)
    after = TAUS >= T_STAR
    batch_path = _batch(with_path, measurements, states)
    batch_plain = _batch(without, measurements, plain_states)
    for i, measurement in enumerate(measurements):
        got = with_path.step(measurement, states[i])
        plain = without.step(measurement, plain_states[i])
        assert got.state_derivative[clock.start] == 1.0
        got_row = type(batch_path)(*(value[i] for value in batch_path))
        plain_row = type(batch_plain)(*(value[i] for value in batch_plain))
        assert got_row.state_derivative[clock.start] == 1.0
        for a, b in ((got, plain), (got_row, plain_row)):
            same = [
                np.array_equal(
                    np.delete(getattr(a, f), clock.start)
                    if f == "state_derivative"
                    else getattr(a, f),
                    getattr(b, f),
                )
                for f in OUTPUTS
            ]
            assert all(same) if after[i] else not all(same), (i, TAUS[i], same)


def test_variants_and_the_compiled_kernel_with_a_path() -> None:
    """with_gains keeps the path; retargeted and frozen drop it; the kernel describes it."""
    r = rig("paper")
    controller = r.controller(reference_path=_path(r))
    assert controller.with_gains(r.gains).reference_path is controller.reference_path
    for variant in (controller.retargeted(r.target + 0.01), controller.frozen()):
        assert variant.reference_path is None
        assert variant.state_size == controller.state_size - 1
    assert controller.settings()["reference_path"] == controller.reference_path.to_dict()  # type: ignore[union-attr]
    assert "reference_path" not in r.controller().settings()
    description = describe_spid(controller)  # the kernel has the path's knots (k > 0)
    assert description.integers[-1] == len(controller.reference_path.trajectory.times)  # type: ignore[union-attr]


# ------------------------------------------------------------------- closed loop, YAML

LINKS = (0.4, 0.35, 0.25)  # [m]


def _planar_urdf() -> str:
    """A planar 3R arm in the x-y plane (joints about z, gravity along −z)."""
    parts = ['<robot name="planar3">', '<link name="base"/>']
    parent, offset = "base", 0.0
    for k, length in enumerate(LINKS):
        mass, izz = 1.0 - 0.2 * k, (1.0 - 0.2 * k) * length**2 / 12
        parts.append(
            f'<link name="link{k}"><inertial><origin xyz="{length / 2} 0 0"/>'
            f'<mass value="{mass}"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="{izz}" iyz="0" '
            f'izz="{izz}"/></inertial></link><joint name="joint{k}" type="revolute">'
            f'<parent link="{parent}"/><child link="link{k}"/><origin xyz="{offset} 0 0"/>'
            '<axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" effort="50" velocity="5"/>'
            "</joint>"
        )
        parent, offset = f"link{k}", length
    parts.append(
        f'<link name="tip"/><joint name="tip_joint" type="fixed"><parent link="{parent}"/>'
        f'<child link="tip"/><origin xyz="{offset} 0 0"/></joint></robot>'
    )
    return "".join(parts)


Q0, Q1 = np.array([0.3, 0.9, 0.6]), np.array([1.4, 0.5, 0.3])
PATH_TIME = 1.0  # T* of the closed-loop path [s]


def _planar_scenario(tmp_path: Path, mode: str, path: bool, backend: str = "python") -> Scenario:
    urdf = tmp_path / "planar3.urdf"
    urdf.write_text(_planar_urdf())
    arm = ArmModel.from_urdf(urdf, tip="tip", task_axes="xy")
    base = scenario_from_arm(
        arm, arm.position(Q1), q0=Q0, kinematic_error=0.1, horizon=2.5, mode=mode
    )
    data = yaml.safe_load(base.to_yaml())
    data["simulation"]["backend"] = backend
    if path:
        data["controller"]["reference_path"] = {
            "knots": quintic_knots(Q0, Q1, PATH_TIME),
            "feed_forward": True,
            "null_space_gain": 5.0,
            "kind": "straight",
            "planning_time": 0.0,
            "goal": Q1.tolist(),
        }
    return Scenario.from_yaml_text(yaml.safe_dump(data))


def _tracking(scenario: Scenario, result: Any) -> np.ndarray:
    """‖X(t) − X_r(t)‖ [m] along a run, X_r of the scenario's path (module docstring)."""
    resolved = scenario.resolve()
    path = resolved.controller().reference_path
    assert path is not None
    position = resolved.regressor.position
    q_p, _ = path.trajectory.evaluate_many(result.t)
    end = position(path.trajectory.evaluate(path.end_time)[0], path.theta_J)
    X_r = resolved.target + (np.array([position(q, path.theta_J) for q in q_p]) - end)
    return np.asarray(np.linalg.norm(result.X - X_r, axis=1))


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_closed_loop_follows_the_path_and_reaches_the_target(tmp_path: Path, mode: str) -> None:
    """A planar 3R arm on a straight-line path follows X_r(t) and ends at X_d.

    The path's ‖X − X_r‖ on the second half of the move is a fraction of the path-less run's
    (whose X heads straight for X_d), the run ends within 1 mm of X_d, the compiled kernel
    gives the same run (to round-off in sampled mode, within the solver's tolerance in
    continuous mode), and the record's YAML carries the section: run again, it repeats the
    run to the bit (sampled mode).
    """
    scenario = _planar_scenario(tmp_path, mode, path=True)
    result = simulate(scenario, progress=False)
    compiled = simulate(_planar_scenario(tmp_path, mode, True, "compiled"), progress=False)
    assert compiled.record.backend.name == "compiled"
    assert compiled.t.shape == result.t.shape
    assert np.allclose(compiled.X, result.X, rtol=0, atol=1e-9 if mode == "sampled" else 1e-5)
    plain = simulate(_planar_scenario(tmp_path, mode, path=False), progress=False)
    track, track_plain = _tracking(scenario, result), _tracking(scenario, plain)
    moving = (result.t >= 0.5 * PATH_TIME) & (result.t <= PATH_TIME)
    final = float(np.linalg.norm(result.X[-1] - result.X_d))
    print(
        f"\n{mode}: ‖X − X_r‖ at t = 0 {track[0] * 1e3:.2f} mm, max on [T*/2, T*] "
        f"{track[moving].max() * 1e3:.2f} mm (no path: {track_plain[moving].max() * 1e3:.1f} mm),"
        f" final ‖X − X_d‖ {final * 1e3:.3f} mm (no path "
        f"{np.linalg.norm(plain.X[-1] - plain.X_d) * 1e3:.2f} mm)"
    )
    assert track[moving].max() < 0.2 * track_plain[moving].max()
    assert final < 1e-3
    again = Scenario.from_yaml_text(result.record.scenario.yaml)
    assert again == scenario
    written = yaml.safe_load(result.record.scenario.yaml)["controller"]["reference_path"]
    assert written["knots"] == quintic_knots(Q0, Q1, PATH_TIME) and written["kind"] == "straight"
    if mode == "sampled":
        rerun = simulate(again, progress=False)
        for field in ("t", "q", "qd", "I", "u"):
            assert np.array_equal(getattr(rerun, field), getattr(result, field)), field


def test_paper_yaml_has_no_path_and_a_section_round_trips() -> None:
    """Without the section the YAML is unchanged (no key); with it, it resolves and reads back."""
    from rled_control.scenario import load_scenario

    repo = Path(__file__).resolve().parent.parent
    paper = load_scenario(repo / "configs" / "paper_case1.yaml")
    assert "reference_path" not in yaml.safe_load(paper.to_yaml())["controller"]
    data = yaml.safe_load(paper.to_yaml())
    knots = quintic_knots(np.array([0.1, 0.2]), np.array([0.3, 0.9]), 0.75)
    data["controller"]["reference_path"] = {"knots": knots, "feed_forward": False}
    scenario = Scenario.from_yaml_text(yaml.safe_dump(data))
    assert Scenario.from_yaml_text(scenario.to_yaml()) == scenario
    controller = scenario.resolve().controller()
    path = controller.reference_path  # type: ignore[attr-defined]
    assert path is not None and not path.feed_forward and path.end_time == 0.75
    np.testing.assert_array_equal(path.theta_J, controller.initial_estimates.theta_J)  # type: ignore[attr-defined]
    data["controller"]["reference_path"]["knots"]["positions"][1] = [0.1]
    with pytest.raises(ValueError, match=r"reference_path\.knots\.positions"):
        Scenario.from_yaml_text(yaml.safe_dump(data)).resolve()


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_paper_case_run_with_a_path_past_its_end_is_the_paper_run(mode: str) -> None:
    """Paper case 1 with a path whose clock starts at T* runs as the paper's law.

    The law is the paper's bit for bit from T* on: in the sampled mode the whole trajectory is
    equal to the bit; in the continuous mode the solver's error norm also counts the clock
    (a state whose error is zero), so its steps may differ: equal to the solver's tolerance.
    """
    from rled_control.scenario import load_scenario
    from rled_control.simulation.run import run_closed_loop

    repo = Path(__file__).resolve().parent.parent
    paper = load_scenario(repo / "configs" / "paper_case1.yaml").with_values(
        {"simulation.mode": mode, "simulation.backend": "python"}
    )
    resolved = paper.resolve()
    plain = resolved.controller()
    assert isinstance(plain, SPIDController)
    knots = quintic_knots(resolved.q0, resolved.q0 + 0.3, 0.5)
    path = ReferencePath(JointTrajectory.from_dict(knots), plain.initial_estimates.theta_J)
    with_path = SPIDController(
        plain.regressor,
        plain.target,
        plain.gains,
        plain.initial_estimates,
        plain.bounds,
        saturation=plain.saturation,
        reference_path=path,
    )
    state0 = np.insert(plain.initial_state(), with_path.desired_current_law.slices.tau.start, 0.5)  # type: ignore[union-attr]
    runs = [
        run_closed_loop(
            resolved.plant(),
            c,
            resolved.q0,
            0.3,
            resolved.simulation,
            progress=False,
            controller_state0=x0,
        )
        for c, x0 in ((plain, None), (with_path, state0))
    ]
    for field in ("q", "qd", "I", "u"):
        a, b = getattr(runs[0], field), getattr(runs[1], field)
        if mode == "sampled":
            assert np.array_equal(a, b), field
        else:
            np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6, err_msg=field)
