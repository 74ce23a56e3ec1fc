"""The report: headline statistics checked against hand-computed values, and its files."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from rled_control.sweep import SweepSpec, plan_sweep
from rled_control.sweep.report import FIGURE_FILES, headline_tables, success_table, write_report
from rled_control.sweep.storage import build_table

CASE1 = Path(__file__).resolve().parent.parent / "configs" / "paper_case1.yaml"
PNG = b"\x89PNG\r\n\x1a\n"


def _frame() -> pd.DataFrame:
    """A table of two levels, statuses and settling times whose statistics are known.

    Level 0.1: 4 successes (settling 1, 2, 3, 4 s) and a diverged run. Level 0.2: 1 success
    (5 s), 1 run that did not reach, 1 error and 1 interrupted run.
    """
    rows = [
        (0.1, "ok", True, 1.0, 1e-4),
        (0.1, "ok", True, 2.0, 2e-4),
        (0.1, "ok", True, 3.0, 3e-4),
        (0.1, "ok", True, 4.0, 4e-4),
        (0.1, "diverged", False, None, 5.0),
        (0.2, "ok", True, 5.0, 6e-4),
        (0.2, "ok", False, None, 2e-2),
        (0.2, "error", False, None, None),
        (0.2, "interrupted", False, None, None),
    ]
    return pd.DataFrame(
        [
            {
                "base": "paper_case1",
                "kinematic_error": level,
                "status": status,
                "reached": reached,
                "reason": ("reached" if reached else "still_converging")
                if status == "ok"
                else status,
                "reason_detail": f"{status} here",
                "settling_time": settling,
                "final_error_norm": final,
            }
            for level, status, reached, settling, final in rows
        ]
    )


def test_success_table_matches_hand_computed_statistics() -> None:
    """Fractions over finished runs; settling median and p90 over successes (by hand)."""
    table = success_table(_frame(), ["kinematic_error"]).set_index("kinematic_error")
    first, second = table.loc[0.1], table.loc[0.2]
    assert first["runs"] == 5 and first["reached"] == 4 and first["success"] == pytest.approx(0.8)
    assert first["settling_median"] == pytest.approx(2.5)  # (2 + 3) / 2
    assert first["settling_p90"] == pytest.approx(3.7)  # 1 + 0.9 × 3 (linear, 4 values)
    assert first["final_error_median"] == pytest.approx(3e-4)
    assert first["diverged"] == 1 and first["error"] == first["stalled"] == 0
    assert second["runs"] == 3 and second["success"] == pytest.approx(1 / 3)
    assert second["settling_median"] == second["settling_p90"] == pytest.approx(5.0)
    assert second["error"] == 1 and second["interrupted"] == 1


def test_headline_splits_by_base_when_bases_vary() -> None:
    """One table per varied axis, grouped by base and level when the base varies too."""
    frame = pd.concat([_frame(), _frame().assign(base="paper_case2")], ignore_index=True)
    ((title, by, table),) = headline_tables(frame, ["base", "kinematic_error"])
    assert by == ["base", "kinematic_error"] and title == "per base and kinematic_error"
    assert len(table) == 4 and list(table["success"].round(3)) == [0.8, 0.333, 0.8, 0.333]
    ((_, by, table),) = headline_tables(frame, ["base"])
    assert by == ["base"] and list(table["runs"]) == [8, 8]


def test_the_report_renders_its_tables_failures_and_figures(tmp_path: Path) -> None:
    """report.md holds the headline rows, why runs missed, the interruption note; PNGs."""
    spec = SweepSpec(bases=[{"config": CASE1}], kinematic_error=[0.1, 0.2], seeds=2)
    plan = plan_sweep(spec)
    frame = build_table(plan, {})  # nothing ran: every run is interrupted
    columns = ("status", "reached", "reason", "reason_detail", "settling_time", "final_error_norm")
    for column in columns:
        frame[column] = _frame()[column].iloc[[0, 1, 5, 6]].to_numpy()
    report = write_report(frame, plan, tmp_path).read_text()
    assert "| 0.1 | 2 | 100 % (2) | 0 | 0 | 0 | 1.5 | 1.9 | 0.15 |" in report
    assert "| 0.2 | 2 | 50 % (1) | 0 | 0 | 0 | 5 | 5 | 10.3 |" in report
    assert "## Why the other runs did not succeed" in report
    assert "| ok | still_converging | 1 | ok here |" in report
    for name in FIGURE_FILES:
        assert (tmp_path / name).read_bytes()[:8] == PNG
        assert f"({name})" in report
    frame.loc[3, ["status", "reason", "reason_detail"]] = ["stalled", "stalled", "at t = 0.1 s"]
    frame.loc[2, "status"] = "interrupted"
    report = write_report(frame, plan, tmp_path).read_text()
    assert "| stalled | stalled | 1 | at t = 0.1 s |" in report
    assert "still_converging" not in report
    assert "**1 runs did not finish**" in report
    assert "| 0.2 | 1 | 0 % (0) | 0 | 1 | 0 | – | – | 20 |" in report
