"""Set-point sequences (rled_control.simulation.setpoints) and the continuation they rest on."""

from __future__ import annotations

import dataclasses
from functools import cache
from typing import Any

import numpy as np
import pytest

from rled_control.controllers.spid.law import SPIDController
from rled_control.errors import InvalidParameterError
from rled_control.integration.settings import SimulationSettings
from rled_control.scenario import ResolvedScenario, load_scenario
from rled_control.simulation.run import run_closed_loop
from rled_control.simulation.setpoints import run_setpoints
from tests.arms import REPO

SERIES = ("q", "qd", "I", "I_d", "u", "X", "e", "theta_J", "theta_K", "theta_L", "theta_KE")


@cache
def paper_case() -> ResolvedScenario:
    """configs/paper_case1.yaml, resolved."""
    return load_scenario(REPO / "configs" / "paper_case1.yaml").resolve()


def controller(gamma: float = 0.0) -> SPIDController:
    """Paper case 1's controller with Γ = ``gamma``."""
    r = paper_case()
    return r.controller().with_gains(dataclasses.replace(r.controller_settings.gains, Gamma=gamma))


def settings(**changes: Any) -> SimulationSettings:
    """Paper case 1's simulation settings with ``changes``."""
    return dataclasses.replace(paper_case().simulation, **changes)


def test_a_sampled_run_split_in_two_is_the_same_run() -> None:
    """Two 1 s runs, the second continuing the first, equal one 2 s run bit for bit (sampled).

    The second starts from the first's last plant sample and its final controller state
    (``final_controller_state``), so every sample is recomputed identically; only the very
    last step's length, horizon − t in floating point, differs by one rounding. The second
    run's record keeps the state it started from.
    """
    r = paper_case()
    sampled = settings(mode="sampled", output_rate=1000.0)
    whole = run_closed_loop(r.plant(), controller(), r.q0, 2.0, sampled, progress=False)
    sequence = run_setpoints(
        r.plant(), controller(), r.q0, [(r.target, 1.0)] * 2, sampled, progress=False
    )
    joined = sequence.result
    np.testing.assert_allclose(joined.t, whole.t, rtol=0, atol=1e-12)
    for field in SERIES:
        got, want = getattr(joined, field), getattr(whole, field)
        np.testing.assert_array_equal(got[:-1], want[:-1], field)
        np.testing.assert_allclose(got[-1], want[-1], rtol=1e-13, atol=1e-15, err_msg=field)
    first, second = sequence.segments
    assert first.final_controller_state is not None
    np.testing.assert_array_equal(first.final_controller_state[4:7], whole.theta_J[1000])
    assert first.record.controller_state0 is None
    assert second.record.controller_state0 == tuple(first.final_controller_state)


def test_a_continuous_run_split_in_two_is_close_to_the_same_run() -> None:
    """In continuous time the split restarts the ODE solver: the runs agree to its tolerance."""
    r = paper_case()
    coarse = settings(output_rate=100.0)
    whole = run_closed_loop(r.plant(), controller(), r.q0, 2.0, coarse)
    joined = run_setpoints(
        r.plant(), controller(), r.q0, [(r.target, 1.2), (r.target, 0.8)], coarse
    ).result
    np.testing.assert_allclose(joined.t, whole.t, atol=1e-12)
    np.testing.assert_allclose(joined.q, whole.q, atol=1e-6)
    np.testing.assert_allclose(joined.theta_J, whole.theta_J, atol=1e-6)


def test_the_joined_result_follows_each_set_point() -> None:
    """Three set-points: time is continuous, e = X − (the set-point in force), each is approached.

    Each segment ends with ‖e‖ below 5 % of its start (the later moves have a slow tail, as
    a fresh run from the same posture has: the posture's slow mode, not the continuation).
    Also: X_d is the last target, the record's horizon the whole sequence's, and the caller's
    metadata is kept.
    """
    r = paper_case()
    targets = [np.array([0.5, 0.55]), np.array([0.7, 0.45]), np.array([0.55, 0.35])]
    run = run_setpoints(
        r.plant(),
        controller(),
        r.q0,
        [(x, 10.0) for x in targets],
        settings(output_rate=100.0),
        metadata={"note": "three set-points"},
    )
    joined = run.result
    assert np.all(np.diff(joined.t) > 0.0) and joined.t[-1] == pytest.approx(30.0)
    np.testing.assert_allclose(run.start_times, [0.0, 10.0, 20.0])
    np.testing.assert_allclose(joined.e, joined.X - run.target_at(joined.t), atol=1e-15)
    np.testing.assert_array_equal(joined.X_d, targets[-1])
    assert joined.record.horizon == pytest.approx(30.0)
    assert joined.metadata == {"note": "three set-points"}
    for segment, target in zip(run.segments, targets, strict=True):
        error = np.linalg.norm(segment.e, axis=1)
        assert error[-1] < 0.05 * error[0]
        np.testing.assert_array_equal(segment.X_d, target)


def test_at_each_rest_the_composite_term_has_pinned_the_believed_tip() -> None:
    """With Γ > 0, at the end of each set-point θ̂_J − θ_J lies in the null space of Y_h(q*).

    So h(q*, θ̂_J) = X(q*): ‖ε‖ < 0.1 mm at every rest, while θ̂_J itself need not equal θ_J
    (m = 2 equations for l = 3 unknowns per rest; DESIGN.md section 5).
    """
    r = paper_case()
    composite = controller(15.0)
    targets = [np.array([0.5, 0.55]), np.array([0.7, 0.45]), np.array([0.35, 0.5])]
    run = run_setpoints(
        r.plant(), composite, r.q0, [(x, 6.0) for x in targets], settings(output_rate=50.0)
    )
    for segment in run.segments:
        q, theta = segment.q[-1], segment.theta_J[-1]
        residual = r.regressor.Y_h(q) @ (theta - r.theta_J_true)
        assert np.linalg.norm(residual) < 1e-4


BAD = {
    "empty": ([], "non-empty"),
    "bad target": ([([0.5], 1.0)], r"setpoints\[0\].target.*2 finite"),
    "zero duration": ([([0.5, 0.5], 0.0)], r"setpoints\[0\].duration.*positive"),
    "not a pair": ([0.5], r"setpoints\[0\].*pair"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_sequences_are_clear_errors(case: str) -> None:
    """An empty sequence, a wrong-length target, a non-positive duration: errors naming it."""
    r = paper_case()
    setpoints, message = BAD[case]
    with pytest.raises(InvalidParameterError, match=message):
        run_setpoints(r.plant(), controller(), r.q0, setpoints)


def test_a_continuation_needs_a_retargetable_controller_and_a_valid_state() -> None:
    """A controller without retargeted is refused; so is a controller_state0 of the wrong size.

    The size check is run_closed_loop's own.
    """
    r = paper_case()
    with pytest.raises(InvalidParameterError, match="retargeted"):
        run_setpoints(r.plant(), object(), r.q0, [(r.target, 1.0)])  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="controller_state0.*17 finite"):
        run_closed_loop(r.plant(), controller(), r.q0, 0.1, controller_state0=np.zeros(3))
