"""The stability check (``check_stability``, ``rled-control check``): its report and verdicts.

Paper case 1 gives a report with its sampled conditions (sample and margins stated, the
failed ones marked) and a stable local verdict; the paper's α raised to 20 is flagged
unstable (exit status 1); the oracle has no paper conditions but a local test.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from rled_control.analysis.stability import check_stability
from rled_control.design.from_arm import scenario_from_arm
from rled_control.scenario import load_scenario, scenario_for
from tests.test_cli_run import run_cli

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"


def alpha_config(tmp_path: Path, alpha: float) -> Path:
    """Paper case 1 with another α, as a file (the URDF path made absolute)."""
    data = yaml.safe_load(CASE1.read_text())
    data["robot"]["urdf"] = str(REPO / "robots" / "urdf" / "liu_poignet_2link.urdf")
    data["gains"]["alpha"] = alpha
    path = tmp_path / f"alpha_{alpha:g}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_paper_case_1_gives_a_report_with_sample_margins_and_verdict() -> None:
    """The report states the sample, prints each condition's margin and failure, and 'stable'."""
    report = check_stability(load_scenario(CASE1), samples=64)
    text = report.format()
    assert "SAMPLED ESTIMATES" in text and "64 configurations" in text
    assert "URDF velocity limits" in text and "all 8 vertices" in text
    for equation in ("(20)", "(33)", "(34)"):
        line = next(row for row in text.splitlines() if row.strip().startswith(equation))
        assert "margin" in line and line.rstrip().endswith("FAILED")
    assert report.conditions is not None
    assert all(condition.margin < 0.0 for condition in report.conditions.conditions)
    assert report.conditions_hold is False
    assert text.splitlines()[-1] == "verdict: stable" and report.local.stable
    rest = report.local.state[:2]
    np.testing.assert_allclose(report.local.state[2:4], 0.0)
    assert np.linalg.norm(rest) > 0.0


def test_alpha_20_is_flagged_unstable_by_the_command(tmp_path: Path) -> None:
    """``rled-control check`` on α = 20: verdict unstable, a growing slowest mode, exit 1."""
    code, stdout, stderr = run_cli("check", str(alpha_config(tmp_path, 20.0)), "--samples", "16")
    assert code == 1, stderr
    assert stdout.splitlines()[-1] == "verdict: unstable"
    slowest = next(line for line in stdout.splitlines() if "slowest:" in line)
    assert "decay rate -" in slowest  # a negative decay rate: it grows
    code, stdout, _ = run_cli("check", str(alpha_config(tmp_path, 5.0)), "--samples", "16")
    assert code == 0 and stdout.splitlines()[-1] == "verdict: stable"


def test_a_holding_condition_is_shown_as_holding(tmp_path: Path) -> None:
    """A huge k_p with a tiny α makes (20) hold: its row ends with 'holds', the others FAILED."""
    data = yaml.safe_load(alpha_config(tmp_path, 0.01).read_text())
    data["gains"]["k_p"] = 1e6
    path = tmp_path / "stiff.yaml"
    path.write_text(yaml.safe_dump(data))
    code, stdout, _ = run_cli("check", str(path), "--samples", "16", "--speed-bound", "2")
    rows = {
        row.strip()[:4]: row for row in stdout.splitlines() if row.strip()[:4] in ("(20)", "(34)")
    }
    assert rows["(20)"].rstrip().endswith("holds") and rows["(34)"].rstrip().endswith("FAILED")
    assert "[2, 2] rad/s or m/s (given)" in stdout
    assert code in (0, 1)


def test_oracle_and_cascades_are_checked_too() -> None:
    """ta_pd: no paper conditions, a local test; a cascade: the Lemma's conditions, said so."""
    oracle = check_stability(scenario_for(load_scenario(CASE1), "ta_pd"), samples=16)
    assert oracle.conditions is None and oracle.reads_true_model
    assert "not applicable" in oracle.format() and "ORACLE" in oracle.format()
    assert oracle.local.stable
    cascade = check_stability(
        scenario_for(load_scenario(CASE1), "approximate_jacobian"), samples=16
    )
    assert cascade.conditions is not None and "Lemma" in cascade.format()
    assert "not adapted" in cascade.format()


def test_any_arm_scenario_is_checked() -> None:
    """A scenario built by the default rules for an arm gets both tests.

    The rules switch the composite term on, so (33c) is among the conditions.
    """
    arm = load_scenario(CASE1).resolve().arm
    scenario = scenario_from_arm(arm, [0.5, 0.55], kinematic_error=0.2, seed=1)
    report = check_stability(scenario, samples=16)
    assert report.conditions is not None
    assert [c.equation for c in report.conditions.conditions] == ["20", "33", "34", "33c"]
    assert report.local.modes and report.verdict == "stable"  # the rules damp the design loop


def test_local_test_says_where_it_froze_the_estimates() -> None:
    """frozen_at="both": the initial and a run's final estimates, each named.

    The final point's modes are those of the loop linearised at the run's final controller
    state (computed here directly), and they differ from the initial point's.
    """
    from rled_control.analysis.linearization import linearise_closed_loop
    from rled_control.simulation import run_closed_loop

    scenario = load_scenario(CASE1)
    report = check_stability(scenario, samples=8, frozen_at="both")
    text = report.format()
    assert "frozen at the initial estimates." in text
    assert "frozen at the estimates a 10 s run of the scenario ends with." in text
    assert len(report.others) == 1
    resolved = scenario.resolve()
    plant, controller = resolved.plant(), resolved.controller()
    run = run_closed_loop(plant, controller, resolved.q0, 10.0, resolved.simulation)
    direct = linearise_closed_loop(plant, controller, resolved.q0, run.final_controller_state)
    final = report.others[0]
    np.testing.assert_allclose(
        sorted(m.eigenvalue.imag for m in final.modes),
        sorted(m.eigenvalue.imag for m in direct.modes),
        atol=1e-6,
    )
    initial = report.local.least_damped.eigenvalue
    assert abs(final.least_damped.eigenvalue - initial) > 1.0  # the point matters
    only_final = check_stability(scenario, samples=8, frozen_at="final")
    assert only_final.local.frozen_at == final.frozen_at and not only_final.others
