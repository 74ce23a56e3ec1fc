"""The figures of rled_control.results.figures draw the result's own data, units and bounds.

The results here are synthetic (seeded random walks), so these tests need no simulation.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from rled_control.results.figures import (
    FIGURES,
    plot_actuator_estimates,
    plot_believed_tip_error,
    plot_currents,
    plot_kinematic_estimates,
    plot_position_errors,
    save_figures,
)
from rled_control.results.result import SimulationResult

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def synthetic_result(*, described: bool = True, truncated: bool = False) -> SimulationResult:
    """A 2-joint, 2-axis, 3-parameter result filled with seeded random walks.

    Its record describes SP-ID's estimates with the paper's bounds, the paper's true motors
    and the true θ_J; with ``described=False`` the estimates have neither bounds nor a true
    quantity and the run knows no θ_J.
    """
    import dataclasses

    from rled_control.controllers.spid.law import SPIDBounds, spid_estimate_info
    from rled_control.plant.actuators import Actuators
    from tests.arms import load_arm
    from tests.records import run_record

    rng = np.random.default_rng(1234)
    t = np.linspace(0.0, 4.0, 401)

    def walk(columns: int, offset: float = 0.0) -> np.ndarray:
        return offset + np.cumsum(rng.normal(scale=0.01, size=(t.size, columns)), axis=0)

    bounds = SPIDBounds([0.1, 0.1, -0.5], [1.0, 1.2, 0.5], theta_K_min=1e-3)
    infos = spid_estimate_info(2, 3, bounds)
    names = ("joint2.x", "tip_joint.x", "tip_joint.y")
    truth: dict[str, float] | None = dict(zip(names, (0.4318, 0.605, 0.1), strict=True))
    if not described:
        infos = tuple(
            dataclasses.replace(info, lower=None, upper=None, positive=False, truth=None)
            for info in infos
        )
        truth = None
    offsets = {
        "theta_J": 0.5,
        "theta_K": 12.0,
        "theta_L": 2.5,
        "theta_R": 11.0,
        "theta_KE": 12.0,
        "theta_KN_prime": 13.0,
    }
    return SimulationResult(
        t=t,
        q=walk(2),
        qd=walk(2),
        I=walk(2),
        I_d=walk(2),
        u=walk(2),
        X=walk(2),
        e=np.exp(-t)[:, None] * np.array([0.3, -0.23]) + walk(2) * 1e-3,
        estimates={info.name: walk(info.size, offsets[info.name]) for info in infos},
        record=run_record(
            load_arm("paper"),
            target=(0.5, 0.55),
            horizon=4.0,
            estimates=infos,
            parameter_names=names,
            actuators=Actuators(
                inductance=[1.0, 1.0],
                resistance=[15.0, 15.0],
                back_emf=[10.0, 8.0],
                torque_constant=[10.0, 8.0],
            ),
            kinematic_parameters=truth,
            name="synthetic",
        ),
        truncated=truncated,
    )


def _line_data(figure: Figure, panel: int) -> list[np.ndarray]:
    return [np.asarray(line.get_ydata()) for line in figure.axes[panel].get_lines()]


def test_position_errors_plot_the_task_errors() -> None:
    """Fig. 3/5: the top panel's curves are e_x(t), e_y(t); the bottom one is ‖e(t)‖."""
    result = synthetic_result()
    figure = plot_position_errors(result)
    curves = _line_data(figure, 0)
    for i in range(2):
        assert any(c.shape == result.t.shape and np.allclose(c, result.e[:, i]) for c in curves)
    norms = _line_data(figure, 1)
    assert any(c.shape == result.t.shape and np.allclose(c, result.error_norm) for c in norms)
    assert figure.axes[1].get_yscale() == "log"


def test_current_plot_shows_tracking_errors_and_real_vs_desired() -> None:
    """Fig. 4/6: top curves are I − I_d per joint; bottom curves are I and I_d per joint."""
    result = synthetic_result()
    figure = plot_currents(result)
    top = _line_data(figure, 0)
    bottom = _line_data(figure, 1)
    for k in range(2):
        assert any(
            c.shape == result.t.shape and np.allclose(c, result.I[:, k] - result.I_d[:, k])
            for c in top
        )
        assert any(c.shape == result.t.shape and np.allclose(c, result.I[:, k]) for c in bottom)
        assert any(c.shape == result.t.shape and np.allclose(c, result.I_d[:, k]) for c in bottom)


@pytest.mark.parametrize("name", list(FIGURES))
def test_every_axis_has_units(name: str) -> None:
    """Every visible panel labels time in seconds and its quantity with a unit in brackets."""
    figure = FIGURES[name](synthetic_result())
    panels = [axes for axes in figure.axes if axes.get_visible()]
    assert panels
    for axes in panels:
        assert "[" in axes.get_ylabel() and "]" in axes.get_ylabel(), axes.get_ylabel()
    assert any(axes.get_xlabel() == "time $t$ [s]" for axes in panels)


def test_kinematic_estimates_show_bounds_and_true_values() -> None:
    """θ̂_J panels: the estimate curve, horizontal lines at both bounds and at the true value."""
    result = synthetic_result()
    figure = plot_kinematic_estimates(result)
    assert len(figure.axes) == 3
    info = result.record.controller.estimate("theta_J")
    truth = result.record.true_values(info)
    assert info.lower is not None and info.upper is not None and truth is not None
    for j, axes in enumerate(figure.axes):
        curves = _line_data(figure, j)
        assert any(
            c.shape == result.t.shape and np.allclose(c, result.theta_J[:, j]) for c in curves
        )
        levels = {float(c[0]) for c in curves if c.size == 2 and c[0] == c[1]}
        for key, value in (("lower", info.lower[j]), ("upper", info.upper[j]), ("true", truth[j])):
            assert value in levels, (key, j, levels)
        assert result.parameter_names[j] in axes.get_ylabel()


def test_estimate_plots_without_metadata_draw_no_reference_lines() -> None:
    """Without bounds or true values in the record, only the estimate curves are drawn."""
    result = synthetic_result(described=False)
    kinematic = plot_kinematic_estimates(result)
    for j in range(3):
        assert len(kinematic.axes[j].get_lines()) == 1
    actuator = plot_actuator_estimates(result)
    visible = [axes for axes in actuator.axes if axes.get_visible()]
    assert len(visible) == 5
    assert all(len(axes.get_lines()) == 2 for axes in visible)  # one curve per joint


def test_actuator_estimates_plot_each_estimate_with_true_constants() -> None:
    """θ̂_K, K̂'_N, L̂, R̂, K̂_E panels draw the result's series and the true motor constants."""
    result = synthetic_result()
    figure = plot_actuator_estimates(result)
    series = [
        (result.theta_K, "torque_constant"),
        (result.theta_KN_prime, "torque_constant"),
        (result.theta_L, "inductance"),
        (result.theta_R, "resistance"),
        (result.theta_KE, "back_emf"),
    ]
    for panel, (values, key) in enumerate(series):
        curves = _line_data(figure, panel)
        levels = {float(c[0]) for c in curves if c.size == 2}
        for k in range(2):
            assert any(c.shape == result.t.shape and np.allclose(c, values[:, k]) for c in curves)
            assert getattr(result.record.actuators, key)[k] in levels


def test_believed_tip_error_is_drawn_beside_the_regulation_error() -> None:
    """Left ‖e(t)‖, right ‖h(q, θ̂_J) − X‖ with h of the paper's arm written out (A4), log scale.

    h(q, θ) = θ₁ (cos q₁, sin q₁) + R(q₁ + q₂) (θ₂, θ₃) for θ_J = (joint2.x, tip_joint.x,
    tip_joint.y).
    """
    result = synthetic_result()
    q, theta = result.q, result.theta_J
    angle = q[:, 0] + q[:, 1]
    believed = np.column_stack(
        (
            theta[:, 0] * np.cos(q[:, 0])
            + theta[:, 1] * np.cos(angle)
            - theta[:, 2] * np.sin(angle),
            theta[:, 0] * np.sin(q[:, 0])
            + theta[:, 1] * np.sin(angle)
            + theta[:, 2] * np.cos(angle),
        )
    )
    figure = plot_believed_tip_error(result)
    left, right = figure.axes[0], figure.axes[1]
    assert any(np.allclose(c, result.error_norm) for c in _line_data(figure, 0))
    expected = np.linalg.norm(believed - result.X, axis=1)
    assert any(
        c.shape == expected.shape and np.allclose(c, expected) for c in _line_data(figure, 1)
    )
    assert left.get_yscale() == right.get_yscale() == "log"


def test_truncated_result_is_marked_in_the_title() -> None:
    """A partial (diverged) record says so, with its last time, in the figure title."""
    figure = plot_position_errors(synthetic_result(truncated=True))
    assert "diverged at t = 4 s" in figure.axes[0].get_title()


def test_save_figures_writes_one_png_per_figure(tmp_path: Path) -> None:
    """save_figures writes every figure of FIGURES as a PNG file and returns their paths."""
    paths = save_figures(synthetic_result(), tmp_path / "figs", dpi=40)
    assert [p.stem for p in paths] == list(FIGURES)
    for path in paths:
        assert path.read_bytes()[:8] == PNG_SIGNATURE
    with pytest.raises(KeyError, match="available"):
        save_figures(synthetic_result(), tmp_path, names=["nope"])


def test_plots_need_no_pyplot_or_display() -> None:
    """Importing and using rled_control.results.figures loads no pyplot (no GUI, no DISPLAY)."""
    code = (
        "import sys, tempfile\n"
        "sys.path.insert(0, 'tests')\n"
        "from test_plots import synthetic_result\n"
        "from rled_control.results.figures import save_figures\n"
        "save_figures(synthetic_result(), tempfile.mkdtemp(), dpi=20, names=['currents'])\n"
        "print('matplotlib.pyplot' in sys.modules)\n"
    )
    env = {"PATH": "/usr/bin:/bin", "HOME": str(Path.home())}
    output = subprocess.run(
        [sys.executable, "-c", code],
        cwd=Path(__file__).resolve().parent.parent,
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    assert output.stdout.strip().splitlines()[-1] == "False"
