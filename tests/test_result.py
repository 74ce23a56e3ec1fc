"""SimulationResult: summary figures against their definitions, and the .npz round trip."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control.controllers.spid.law import SPIDBounds, spid_estimate_info
from rled_control.errors import SimulationDivergedError
from rled_control.integration.settings import SimulationSettings
from rled_control.results.record import RunRecord
from rled_control.results.result import ResultFileError, ResultNotFoundError, SimulationResult
from rled_control.results.summary import summarize
from rled_control.simulation.run import run_closed_loop
from tests import spid_setup as paper
from tests.records import run_record


@pytest.fixture(scope="module")
def short_run() -> SimulationResult:
    """A 0.3 s run of the paper's case 1 (metadata with bounds, actuators, scenario text)."""
    return run_closed_loop(
        paper.plant(),
        paper.controller(1),
        paper.initial_joints(),
        0.3,
        progress=False,
        metadata={"scenario_yaml": "horizon: 0.3\n", "note": np.array([1.0, 2.0])},
    )


def _synthetic(
    e: np.ndarray,
    theta_J: np.ndarray | None = None,
    *,
    bounds: SPIDBounds | None = None,
    horizon: float = 1.0,
    wall_time: float | None = None,
) -> SimulationResult:
    """A hand-made result with error e (N, 2) on a 0.1 s grid, SP-ID's estimates recorded.

    Without ``bounds`` the record describes θ̂_J as unbounded.
    """
    count = e.shape[0]
    t = np.arange(count) * 0.1
    rng = np.random.default_rng(0)
    current = rng.normal(size=(count, 2))
    infos = spid_estimate_info(2, 3, bounds if bounds is not None else paper.BOUNDS)
    if bounds is None:
        infos = (dataclasses.replace(infos[0], lower=None, upper=None), *infos[1:])
    estimates = {info.name: np.ones((count, info.size)) for info in infos}
    estimates["theta_J"] = np.full((count, 3), 0.5) if theta_J is None else theta_J
    estimates["theta_K"] = np.full((count, 2), 3.0)
    return SimulationResult(
        t=t,
        q=np.zeros((count, 2)),
        qd=np.zeros((count, 2)),
        I=current,
        I_d=current - 0.5,
        u=rng.normal(size=(count, 2)) * 10.0,
        X=e + 1.0,
        e=e,
        estimates=estimates,
        record=run_record(
            paper.arm(),
            target=(1.0, 1.0),
            horizon=horizon,
            estimates=infos,
            parameter_names=("joint2.x", "tip_joint.x", "tip_joint.y"),
        ),
        wall_time=wall_time,
    )


def test_save_and_load_round_trip_every_field(short_run: SimulationResult, tmp_path: Path) -> None:
    """save/load round-trips every field.

    load(save(r)) reproduces every array, name, the metadata (JSON) and the marker;
    '.npz' is appended when missing.
    """
    written = short_run.save(tmp_path / "sub" / "run")
    assert written == tmp_path / "sub" / "run.npz" and written.exists()
    loaded = SimulationResult.load(written)
    for name in (
        "t",
        "q",
        "qd",
        "I",
        "I_d",
        "u",
        "X",
        "e",
        "X_d",
        "theta_J",
        "theta_K",
        "theta_L",
        "theta_R",
        "theta_KE",
        "theta_KN_prime",
    ):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(short_run, name), err_msg=name)
    assert sorted(loaded.estimates) == sorted(short_run.estimates)
    assert loaded.parameter_names == short_run.parameter_names
    assert loaded.joint_names == short_run.joint_names
    assert loaded.task_axes == short_run.task_axes
    assert loaded.record == short_run.record
    assert loaded.metadata == short_run.metadata
    assert loaded.metadata["note"] == [1.0, 2.0]  # numpy converted to JSON lists
    assert loaded.metadata["scenario_yaml"] == "horizon: 0.3\n"
    assert loaded.truncated is False
    assert loaded.wall_time == short_run.wall_time and loaded.divergence is None
    assert summarize(loaded).to_dict() == summarize(short_run).to_dict()


def test_run_record_round_trips_through_json(short_run: SimulationResult) -> None:
    """RunRecord.from_json(to_json()) through a JSON text gives an equal record.

    Checked on a real run's record, and again with a scenario part and a sampled-mode noise
    setting so that every optional part is exercised; a changed field gives an unequal one.
    """
    from rled_control.integration.settings import MeasurementNoise
    from rled_control.results.record import ScenarioRecord

    record = short_run.record
    noisy = dataclasses.replace(
        record,
        simulation=SimulationSettings(mode="sampled", noise=MeasurementNoise(1e-4, 1e-3, 7)),
        scenario=ScenarioRecord("case", "name: case\n", "ur5", {"joint2.x": 0.4318}),
    )
    for original in (record, noisy):
        again = RunRecord.from_json(json.loads(json.dumps(original.to_json())))
        assert again == original
    assert dataclasses.replace(record, horizon=0.4) != record
    assert record.arm.joint_names == ("joint1", "joint2")
    assert record.controller.type == "spid"
    assert [info.name for info in record.controller.estimates] == [
        info.name for info in paper.controller(1).estimate_info
    ]


def test_truncated_result_round_trips_with_its_marker(tmp_path: Path) -> None:
    """The partial result of a diverged run keeps truncated=True and the divergence data."""
    with pytest.raises(SimulationDivergedError) as info:
        run_closed_loop(
            paper.plant(),
            paper.controller(1),
            paper.initial_joints(),
            1.0,
            SimulationSettings(max_joint_velocity=0.05),
            progress=False,
        )
    partial = info.value.result
    loaded = SimulationResult.load(partial.save(tmp_path / "partial.npz"))
    assert loaded.truncated is True
    assert loaded.divergence is not None and loaded.divergence.reason == info.value.reason
    assert loaded.divergence == partial.divergence
    np.testing.assert_array_equal(loaded.t, partial.t)


def test_load_rejects_files_that_are_not_results(tmp_path: Path) -> None:
    """A foreign .npz, a text file, an old-format file and a missing file give clear errors."""
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ResultFileError, match="format marker"):
        SimulationResult.load(tmp_path / "other.npz")
    np.savez(tmp_path / "old.npz", format=np.array("rled-control-result/1"), t=np.zeros(3))
    with pytest.raises(ResultFileError, match="older format.*scenario.yaml"):
        SimulationResult.load(tmp_path / "old.npz")
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(ResultFileError, match="not an .npz"):
        SimulationResult.load(tmp_path / "text.npz")
    with pytest.raises(FileNotFoundError):
        SimulationResult.load(tmp_path / "missing.npz")


def _damaged(path: Path, source: Path, **changes: Any) -> Path:
    """A copy of the result file ``source`` with some fields replaced (``None``: removed)."""
    with np.load(source) as archive:
        fields = {name: archive[name] for name in archive.files}
    for name, value in changes.items():
        if value is None:
            del fields[name]
        else:
            fields[name] = value
    np.savez(path, **fields)
    return path


def _npy(path: Path) -> None:
    """A plain .npy array file (not an archive) at ``path``."""
    with path.open("wb") as stream:
        np.save(stream, np.zeros(3))


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p, good: p.write_text("hello\n"), r"not an \.npz \(zip\) archive"),
        (lambda p, good: p.write_bytes(b""), r"not an \.npz \(zip\) archive"),
        (
            lambda p, good: p.write_bytes(good.read_bytes()[: good.stat().st_size // 2]),
            "cut short",
        ),
        (lambda p, good: _npy(p), r"not an \.npz \(zip\) archive"),
        (
            lambda p, good: np.savez(p, format=np.array([{"a": 1}], dtype=object)),
            "field 'format' holds pickled Python objects",
        ),
        (
            lambda p, good: _damaged(p, good, q=np.array([{"a": 1}], dtype=object)),
            "field 'q' holds pickled Python objects",
        ),
        (lambda p, good: _damaged(p, good, q=None), r"missing fields \['q'\]"),
        (lambda p, good: _damaged(p, good, t=np.array("abc")), "field 't' holds <U3 values"),
        (lambda p, good: _damaged(p, good, metadata=np.array("{x")), "'metadata' is not JSON"),
        (lambda p, good: _damaged(p, good, metadata=np.array("[1]")), "a JSON list, not a dict"),
        (lambda p, good: _damaged(p, good, record=np.array("[1, 2")), "'record' is not JSON"),
        (
            lambda p, good: _damaged(p, good, record=np.array('{"arm": {}}')),
            "unreadable run record",
        ),
        (
            lambda p, good: _damaged(p, good, divergence=np.array('{"time": 1}')),
            r"field 'divergence' is not \{time, reason\}",
        ),
        (
            lambda p, good: _damaged(p, good, q=np.zeros((2, 2))),
            r"inconsistent fields: invalid q = \(2, 2\)",
        ),
    ],
    ids=[
        "text",
        "empty",
        "cut-short",
        "npy",
        "pickled-marker",
        "pickled-field",
        "missing-field",
        "text-series",
        "bad-json",
        "json-list",
        "bad-record-json",
        "bad-record",
        "bad-divergence",
        "bad-shape",
    ],
)
def test_load_refuses_every_kind_of_non_result_file_without_unpickling(
    make: Any, message: str, short_run: SimulationResult, tmp_path: Path
) -> None:
    """Each kind of foreign or damaged file is a ResultFileError that names what is wrong.

    No message suggests ``allow_pickle``: pickled content is refused, never loaded.
    """
    good = short_run.save(tmp_path / "good.npz")
    bad = tmp_path / "bad.npz"
    make(bad, good)
    with pytest.raises(ResultFileError, match=message) as caught:
        SimulationResult.load(bad)
    assert "allow_pickle" not in str(caught.value)
    assert str(caught.value).startswith(f"'{bad}' is not a rled-control result file: ")


def test_load_names_a_missing_file_or_a_folder(tmp_path: Path) -> None:
    """A missing path is ResultNotFoundError (a FileNotFoundError); a folder a ResultFileError."""
    with pytest.raises(ResultNotFoundError, match="result file not found: '.*missing.npz'"):
        SimulationResult.load(tmp_path / "missing.npz")
    with pytest.raises(ResultFileError, match="it is a folder"):
        SimulationResult.load(tmp_path)


def test_an_interrupted_save_keeps_the_previous_file(
    short_run: SimulationResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A save interrupted mid-write leaves the file it replaces intact and no temporary file."""
    path = short_run.save(tmp_path / "result.npz")
    before = path.read_bytes()

    def interrupted(stream: Any, **arrays: Any) -> None:
        stream.write(b"PK\x03\x04 half an archive")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", interrupted)
    with pytest.raises(KeyboardInterrupt):
        short_run.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.npz"]


def test_settling_time_is_the_first_time_after_which_the_error_stays_in_the_band() -> None:
    """The settling time agrees with a brute-force search.

    summary()['settling_time'] equals a brute-force search over the samples; None when
    the last sample is outside the band; t[0] when it never leaves it.
    """
    rng = np.random.default_rng(8)
    for _ in range(20):
        magnitude = rng.uniform(0.0, 2e-3, size=30)
        e = np.stack((magnitude, np.zeros(30)), axis=1)
        result = _synthetic(e)
        inside = magnitude <= 1e-3
        expected = next((result.t[k] for k in range(30) if np.all(inside[k:])), None)
        assert summarize(result).to_dict()["settling_time"] == expected
    assert summarize(_synthetic(np.zeros((5, 2)))).to_dict()["settling_time"] == 0.0
    assert summarize(_synthetic(np.full((5, 2), 1.0))).to_dict()["settling_time"] is None
    tolerant = summarize(_synthetic(np.full((5, 2), 1.0)), tolerance=2.0).to_dict()
    assert tolerant["settling_time"] == 0.0 and tolerant["tolerance"] == 2.0


def test_summary_figures_match_their_definitions() -> None:
    """Final error norm, peaks, RMS and final current error, horizon, bound checks.

    And the final believed-tip error ‖h(q, θ̂_J) − X‖, with h of the paper's arm written out.
    """
    rng = np.random.default_rng(9)
    e = rng.normal(size=(12, 2)) * 1e-3
    unit_box = SPIDBounds([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    result = _synthetic(e, bounds=unit_box, horizon=1.1, wall_time=0.25)
    summary = summarize(result).to_dict()
    assert summary["final_error_norm"] == pytest.approx(float(np.hypot(*e[-1])))
    assert summary["peak_current"] == pytest.approx(float(np.max(np.abs(result.I))))
    assert summary["peak_voltage"] == pytest.approx(float(np.max(np.abs(result.u))))
    norms = np.linalg.norm(result.I - result.I_d, axis=1)
    assert summary["rms_current_error"] == pytest.approx(float(np.sqrt(np.mean(norms**2))))
    assert summary["final_current_error"] == pytest.approx(float(norms[-1]))
    assert summary["horizon"] == 1.1 and summary["wall_time"] == 0.25
    assert summary["simulated_time"] == pytest.approx(1.1)
    assert summary["theta_J_in_bounds"] is True and summary["theta_K_positive"] is True
    assert summary["theta_K_in_bounds"] is True
    outside = np.full((12, 3), 0.5)
    outside[4, 1] = 1.01
    assert (
        summarize(_synthetic(e, outside, bounds=unit_box)).to_dict()["theta_J_in_bounds"] is False
    )
    unbounded = _synthetic(e)  # the record describes θ̂_J without bounds
    assert unbounded.in_bounds("theta_J") is None
    assert "theta_J_in_bounds" not in summarize(unbounded).to_dict()
    # estimates the law neither bounds nor needs positive get no such figure
    checks = ("_in_bounds", "_positive")
    assert not any(
        key.startswith(("theta_L_", "theta_R_")) and key.endswith(checks) for key in summary
    )
    # the believed tip at q = 0: h = (θ₁ + θ₂, θ₃) = (1.0, 0.5) for the paper's arm (A4)
    believed = np.array([1.0, 0.5])
    assert summary["final_believed_tip_error"] == pytest.approx(
        float(np.linalg.norm(believed - result.X[-1]))
    )


def test_result_arrays_are_read_only_and_shapes_are_checked() -> None:
    """Arrays are frozen; a series with the wrong number of rows is rejected."""
    result = _synthetic(np.zeros((4, 2)))
    with pytest.raises(ValueError):
        result.q[0, 0] = 1.0
    with pytest.raises(ValueError, match="rows"):
        SimulationResult(**{**result.__dict__, "u": np.zeros((3, 2))})
    with pytest.raises(ValueError, match="theta_K"):
        SimulationResult(**{**result.__dict__, "estimates": {"theta_J": result.theta_J}})
    with pytest.raises(AttributeError, match="this run's estimates"):
        _ = result.theta_X


def test_joint_limit_violations_report_the_largest_excursion() -> None:
    """Joints beyond their limits are named with max(lower − q, q − upper); none without limits."""
    from rled_control.scenario import load_scenario, simulate

    scenario = load_scenario(
        Path(__file__).resolve().parent.parent / "configs" / "paper_case1.yaml"
    )
    result = simulate(scenario.model_copy(update={"horizon": 0.05}), progress=False)
    assert result.joint_limit_violations() == {}
    q = result.q

    def with_limits(lower: list[float], upper: list[float]) -> SimulationResult:
        arm = dataclasses.replace(result.record.arm, lower_limits=lower, upper_limits=upper)
        return dataclasses.replace(result, record=dataclasses.replace(result.record, arm=arm))

    inf = float("inf")
    narrowed = with_limits([float(q[:, 0].min()) + 0.01, -inf], [inf, float(q[:, 1].max()) - 0.02])
    violations = narrowed.joint_limit_violations()
    assert set(violations) == set(result.joint_names)
    assert violations[result.joint_names[0]] == pytest.approx(0.01)
    assert violations[result.joint_names[1]] == pytest.approx(0.02)
    assert with_limits([-inf, -inf], [inf, inf]).joint_limit_violations() == {}
