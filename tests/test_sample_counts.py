"""Horizons and rates whose sample counts no run can count: a clear error, never a traceback.

A run counts its output samples (horizon × output rate) and, in sampled mode, its controller
samples (horizon × sample rate) in int64 (the kernel's sample index, NumPy's sizes); the
bound is :data:`rled_control.integration.settings.MAX_SAMPLES` (2^62) and a rate is at most
:data:`~rled_control.integration.settings.MAX_RATE`. The command line is run in a child process.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from rled_control.errors import InvalidParameterError, SampleCountError
from rled_control.integration.settings import (
    MAX_RATE,
    MAX_SAMPLES,
    SimulationSettings,
    check_sample_counts,
)

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"


def _run(*arguments: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rled_control.cli", "run", *arguments, "--no-figures"],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )


def test_a_horizon_option_beyond_the_count_is_a_usage_error(tmp_path: Path) -> None:
    """``--horizon 1e308``: exit 2, one line naming --horizon, its value and the longest fit.

    Nothing is written (the check comes before the output folder).
    """
    done = _run(str(CASE1), "--horizon", "1e308", "--out", str(tmp_path / "o"), cwd=REPO)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("rled-control run: error: --horizon 1e+308: ")
    assert "at most 4.61e+15 s at this rate" in line and "output_rate 1000 Hz" in line
    assert not (tmp_path / "o").exists()


def test_a_sample_rate_beyond_the_highest_rate_is_a_config_error(tmp_path: Path) -> None:
    """``simulation.sample_rate: 1e300`` in YAML: exit 2 naming the path, value and range."""
    text = CASE1.read_text().replace("sample_rate: 1000.0", "sample_rate: 1.0e300")
    config = tmp_path / "fast.yaml"
    config.write_text(text.replace("../robots/urdf/", f"{REPO / 'robots' / 'urdf'}/"))
    done = _run(str(config), "--mode", "sampled", "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert "simulation.sample_rate: must be at most 4.61e+24 Hz" in line
    assert "got 1e+300 Hz" in line


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_the_count_bound_is_where_the_rule_puts_it(mode: str) -> None:
    """Horizon × rate = MAX_SAMPLES passes; the next horizon up is refused, naming the rate.

    In sampled mode the controller samples (sample_rate) count, not only the recorded ones.
    """
    settings = SimulationSettings(mode=mode, sample_rate=1e9, output_rate=1e3)
    rate = settings.sample_rate if mode == "sampled" else settings.recorded_rate
    longest = MAX_SAMPLES / rate
    check_sample_counts(longest, settings)
    with pytest.raises(SampleCountError) as caught:
        check_sample_counts(longest * (1 + 1e-12), settings)
    error = caught.value
    assert isinstance(error, InvalidParameterError) and error.name == "horizon"
    assert error.rate_name == ("sample_rate" if mode == "sampled" else "output_rate")
    assert error.max_horizon == pytest.approx(longest)


def test_a_rate_above_the_highest_is_refused_by_the_settings() -> None:
    """A sample or output rate above MAX_RATE is an InvalidParameterError naming it."""
    for name in ("sample_rate", "output_rate"):
        with pytest.raises(InvalidParameterError) as caught:
            SimulationSettings(**{name: MAX_RATE * 2})
        assert caught.value.name == name
    SimulationSettings(sample_rate=MAX_RATE, output_rate=MAX_RATE)
