"""Monte-Carlo and grid sweeps of scenarios, on Dask distributed.

A sweep varies base scenarios along axes (seeds, error levels, targets, modes, and any
scenario field by its path), runs every combination on a Dask cluster (or in-process),
writes one row per run as it finishes, and renders a report::

    from rled_control.sweep import ConfigBase, SweepSpec, run_sweep

    spec = SweepSpec(
        bases=[ConfigBase(config="configs/paper_case1.yaml")],
        kinematic_error=[0.0, 0.1, 0.2],
        seeds=10,
        overrides={"horizon": 5.0},
    )
    table = run_sweep(spec)  # also out/sweeps/paper_case1/runs.parquet and report.md

The modules, one concept each: :mod:`~rled_control.sweep.spec` (the spec and its
validation), :mod:`~rled_control.sweep.paths` (scenario fields by path),
:mod:`~rled_control.sweep.recipe` (the scenario of one run, and what each named axis
means), :mod:`~rled_control.sweep.targets` (reachable targets),
:mod:`~rled_control.sweep.plan` (every run and its id), :mod:`~rled_control.sweep.rows`
(one run, one row), :mod:`~rled_control.sweep.storage` (log, table, resume),
:mod:`~rled_control.sweep.engine` (Dask) and :mod:`~rled_control.sweep.report`.
"""

from rled_control.sweep.engine import (
    ClusterLostError,
    SchedulerUnreachableError,
    WorkerEnvironmentError,
    connect,
    local_cluster,
    run_sweep,
)
from rled_control.sweep.plan import PlannedRun, SweepPlan, plan_sweep
from rled_control.sweep.spec import (
    ArmBase,
    ConfigBase,
    Distribution,
    RandomSampling,
    ScenarioBase,
    SweepSpec,
    SweepSpecError,
    load_sweep_spec,
)
from rled_control.sweep.storage import read_table

__all__ = [
    "ArmBase",
    "ClusterLostError",
    "ConfigBase",
    "Distribution",
    "PlannedRun",
    "RandomSampling",
    "ScenarioBase",
    "SchedulerUnreachableError",
    "SweepPlan",
    "SweepSpec",
    "SweepSpecError",
    "WorkerEnvironmentError",
    "connect",
    "load_sweep_spec",
    "local_cluster",
    "plan_sweep",
    "read_table",
    "run_sweep",
]
