"""``rled_control.compare`` and ``rled-control compare``: same plant, its metrics, its files.

Paper case 1 is compared over a short horizon; every run must share the true plant, start,
target and initial estimates, and each figure of merit is recomputed here from the record by
an independent formula. The slow-motor config makes a baseline diverge: the divergence is a
row of the table, not an error.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest

import rled_control
from rled_control.analysis.comparison import Comparison
from rled_control.analysis.comparison_figures import plot_current_errors, plot_error_norms
from rled_control.config.registry import UnknownControllerError, compared_controllers
from rled_control.errors import InvalidParameterError
from rled_control.results.result import SimulationResult
from rled_control.results.summary import summarize
from rled_control.scenario import Scenario, load_scenario
from tests.test_cli_run import run_cli

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
SLOW = REPO / "configs" / "paper_case1_slow_motor.yaml"


@cache
def short_case1() -> Scenario:
    """Paper case 1 over 2 s."""
    return load_scenario(CASE1).model_copy(update={"horizon": 2.0})


@cache
def comparison() -> Comparison:
    """The four controllers on paper case 1 over 2 s."""
    return rled_control.compare(short_case1())


def test_every_controller_runs_on_the_same_plant_start_and_estimates() -> None:
    """The records share the motors, damping, q(0), target, horizon and the shared estimates."""
    entries = comparison().entries
    assert [entry.controller for entry in entries] == list(compared_controllers())
    records = [entry.result.record for entry in entries if entry.result is not None]
    assert len(records) == 4
    first = records[0]
    for record in records[1:]:
        np.testing.assert_array_equal(record.q0, first.q0)
        np.testing.assert_array_equal(record.target, first.target)
        np.testing.assert_array_equal(record.actuators.inductance, first.actuators.inductance)
        np.testing.assert_array_equal(record.damping, first.damping)
        assert record.horizon == first.horizon
    spid_theta = entries[0].result.theta_J[0]
    for entry in entries[1:3]:  # the cascades start from SP-ID's θ̂_J and θ̂_K
        np.testing.assert_array_equal(entry.result.theta_J[0], spid_theta)
        np.testing.assert_array_equal(entry.result.theta_K[0], entries[0].result.theta_K[0])
    assert [entry.reads_true_model for entry in entries] == [False, False, False, True]


def _independent_metrics(result: SimulationResult) -> dict[str, float]:
    e = result.e
    direction = e[0] / np.linalg.norm(e[0])
    power = np.abs(result.u * result.I).sum(axis=1)
    return {
        "overshoot": max(0.0, float(-(e @ direction).min())),
        "energy": float(np.trapezoid(power, result.t)),
        "peak_current": float(np.abs(result.I).max()),
        "peak_voltage": float(np.abs(result.u).max()),
        "final_error": float(np.linalg.norm(e[-1])),
    }


@pytest.mark.parametrize("controller", compared_controllers())
def test_metrics_match_independent_computations(controller: str) -> None:
    """Overshoot, energy, peaks, final error and settling time recomputed from the record."""
    entry = comparison().entry(controller)
    assert entry.result is not None and entry.metrics is not None
    expected = _independent_metrics(entry.result)
    metrics = entry.metrics
    assert metrics.overshoot == pytest.approx(expected["overshoot"], abs=1e-12)
    assert metrics.electrical_energy == pytest.approx(expected["energy"], rel=1e-9)
    assert metrics.peak_current == pytest.approx(expected["peak_current"])
    assert metrics.peak_voltage == pytest.approx(expected["peak_voltage"])
    assert metrics.final_error == pytest.approx(expected["final_error"])
    assert metrics.settling_time == entry.result.settling_time(1e-3)
    summary = summarize(entry.result).to_dict()
    assert (metrics.reached, metrics.reason) == (summary["reached"], summary["reason"])


def test_the_table_marks_the_oracle_and_lists_every_run() -> None:
    """comparison.md: one row per controller, the oracle marked, the columns of the brief."""
    table = comparison().to_markdown()
    rows = [line for line in table.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) == 5  # the header and four runs
    for column in ("reached", "why", "settling", "final ‖e‖", "overshoot", "peak", "∫Σ"):
        assert column in rows[0]
    assert "ta_pd (ORACLE: reads the true model)" in rows[4]
    assert all(name in table for name in compared_controllers())
    assert "current-loop bandwidth ω_c" in table


def test_write_puts_the_table_figures_and_each_run_in_the_folder(tmp_path: Path) -> None:
    """comparison.md, three PNG overlays, and per controller a scenario that reloads."""
    written = comparison().write(tmp_path)
    assert (tmp_path / "comparison.md").read_text() == comparison().to_markdown()
    for name in ("error_norm", "current_error", "voltage"):
        assert (tmp_path / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    for entry in comparison().entries:
        again = load_scenario(tmp_path / entry.controller / "scenario.yaml", check=False)
        assert again == entry.scenario
        loaded = SimulationResult.load(tmp_path / entry.controller / "result.npz")
        np.testing.assert_array_equal(loaded.q, entry.result.q)
    assert len(written) == 3 + 4 * 2 + 1


def test_overlay_figures_have_a_line_per_controller() -> None:
    """‖e‖: one line per run (plus the band); I − I_d: one panel per joint, a line per run."""
    errors = plot_error_norms(comparison())
    assert len(errors.axes[0].get_lines()) == 4 + 1
    currents = plot_current_errors(comparison())
    assert len(currents.axes) == 2
    assert all(len(axes.get_lines()) == 4 + 1 for axes in currents.axes)  # + the zero line


def test_a_diverging_baseline_is_a_row_not_an_error() -> None:
    """10x inductance: the frozen-estimate cascade diverges; its partial record is measured."""
    scenario = load_scenario(SLOW).model_copy(update={"horizon": 1.0})
    found = rled_control.compare(scenario, ["approximate_jacobian"])
    entry = found.entry("approximate_jacobian")
    assert entry.stopped is not None and entry.result is not None and entry.result.truncated
    assert entry.metrics is not None and not entry.metrics.reached
    assert entry.metrics.reason == "diverged"
    assert "| approximate_jacobian | no | diverged |" in found.to_markdown()


def test_bad_controller_lists_are_refused() -> None:
    """An unknown name lists the registered ones; a repeated or empty list is refused."""
    with pytest.raises(UnknownControllerError):
        rled_control.compare(short_case1(), ["spid", "nope"])
    with pytest.raises(InvalidParameterError, match="each once"):
        rled_control.compare(short_case1(), ["spid", "spid"])
    with pytest.raises(InvalidParameterError):
        rled_control.compare(short_case1(), [])


def test_the_command_writes_the_comparison(tmp_path: Path) -> None:
    """``rled-control compare CONFIG --controllers spid ta_pd --horizon 1``: exit 0, its files."""
    out = tmp_path / "cmp"
    code, stdout, stderr = run_cli(
        "compare",
        str(CASE1),
        "--controllers",
        "spid",
        "ta_pd",
        "--horizon",
        "1",
        "--out",
        str(out),
        "--no-progress",
        "--no-figures",
    )
    assert code == 0, stderr
    assert "| spid |" in stdout and "ta_pd (ORACLE" in stdout
    assert (out / "comparison.md").is_file() and not (out / "error_norm.png").exists()
    for name in ("spid", "ta_pd"):
        assert (out / name / "summary.json").is_file() and (out / name / "scenario.yaml").is_file()
