"""The kernel's packed float layouts (rled_control.compiled.layout, .packing) and its sources.

The layouts are declared once in Python; the kernel's C++ header is generated from them. These
tests check that the generated header says what the declaration says, that the kernel compiled
from it computes the same spans, that a run's description unpacks to the run's own values,
that a Python packing which disagrees with the compiled header is caught by the kernel's
self-test, that the cache key follows the declaration, and that the package data ships every
file the build reads.
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rled_control.compiled import build, packing
from rled_control.compiled.describe import NotCompiledError, describe_loop
from rled_control.compiled.layout import Dimensions, Field, Layout, LayoutError
from rled_control.compiled.loop import CompiledLoop
from rled_control.compiled.selection import choose_backend
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.saturation import LinearSaturation
from rled_control.controllers.spid.law import SPIDController, SPIDGains
from rled_control.errors import CompiledBackendUnavailableError
from rled_control.integration.settings import SimulationSettings
from rled_control.plant.joint_stops import JointStops
from rled_control.plant.rled_plant import RLEDPlant
from tests import spid_setup
from tests.browser import in_ci

REPO = Path(__file__).resolve().parent.parent
DIMENSIONS = (
    Dimensions(2, 2, 3),
    Dimensions(7, 3, 30),
    Dimensions(1, 1, 0),
    Dimensions(6, 3, 0),
    Dimensions(3, 2, 4, 5),  # a reference path of 5 knots
)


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


def full_run() -> tuple[RLEDPlant, SPIDController]:
    """The paper arm with every optional part on.

    Stops, a voltage limit, off-diagonal damping, a linear saturation, the barrier and the
    composite term (Γ > 0).
    """
    arm = spid_setup.arm()
    motors = dataclasses.replace(spid_setup.ACTUATORS, voltage_limit=np.array([40.0, 35.0]))
    stops = JointStops(
        lower=np.array([-2.0, -2.5]),
        upper=np.array([2.1, 2.6]),
        stiffness=np.array([500.0, 400.0]),
        damping=np.array([5.0, 4.0]),
    )
    plant = RLEDPlant(arm, motors, np.array([[1.0, 0.2], [0.2, 1.5]]), stops)
    gains = spid_setup.gains(Gamma=np.array([3.0, 4.0]))
    controller = SPIDController(
        spid_setup.regressor(),
        spid_setup.TARGET,
        gains,
        spid_setup.estimates(1),
        spid_setup.BOUNDS,
        saturation=LinearSaturation(gamma=0.2, knee=0.5),
        limit_avoidance=LimitAvoidance(
            lower=np.array([-1.9, -2.4]),
            upper=np.array([2.0, 2.5]),
            width=np.array([0.3, 0.2]),
            strength=np.array([2.0, 3.0]),
        ),
    )
    return plant, controller


# ----------------------------------------------------------------------------- the declaration


def _evaluate(expression: str, dimensions: Dimensions) -> int:
    value = 1
    for factor in expression.split("*"):
        factor = factor.strip()
        value *= int(factor) if factor.isdigit() else int(getattr(dimensions, factor))
    return value


def test_the_generated_header_declares_each_field_in_order_with_its_size() -> None:
    """The generated ``layout.hpp``, parsed, says what the declaration says.

    Per struct, the members and the offsets its constructor computes are the declaration's
    fields, in order, with their sizes.
    """
    header = packing.kernel_header()
    for layout in packing.KERNEL_LAYOUTS:
        body = re.search(rf"struct {layout.name} \{{(.*?)\n\}};", header, re.DOTALL)
        assert body is not None, layout.name
        members = re.findall(r"^  Span (\w+);\s+/\* \(([^)]*)\)", body.group(1), re.MULTILINE)
        assert members == [(item.name, item.size) for item in layout.fields]
        steps = re.findall(r"^    (\w+) = Span\{at, ([^}]*)\};\n    at \+= ([^;]*);", body.group(1),
                           re.MULTILINE)  # fmt: skip
        assert [name for name, _, _ in steps] == list(layout.names)
        for dimensions in DIMENSIONS:
            at = 0
            spans = layout.spans(dimensions)
            for name, count, advance in steps:
                assert count == advance
                assert spans[name] == slice(at, at + _evaluate(count, dimensions))
                at += _evaluate(count, dimensions)
            assert at == layout.size(dimensions)


def test_the_spid_gains_are_laid_out_in_the_order_of_spidgains() -> None:
    """The controller layout's gains follow SPIDGains' fields (the flag, not packed, skipped)."""
    gains = [name for name in packing.SPID_FLOATS.names if name in packing.SPID_GAIN_SIZES]
    declared = [f.name for f in dataclasses.fields(SPIDGains) if f.name != "allow_zero_integral"]
    assert gains == declared


def test_a_layout_refuses_what_does_not_fit_it() -> None:
    """A layout refuses what does not fit it, with a LayoutError (a ValueError) naming it.

    Bad sizes, duplicate names, missing, unknown or wrongly sized values.
    """
    with pytest.raises(LayoutError, match="size 'n\\+1'"):
        Field("x", "n+1", "")
    with pytest.raises(LayoutError, match="declared twice"):
        Layout("L", "", (Field("a", "n", ""), Field("a", "1", "")))
    layout = Layout("L", "", (Field("a", "n", ""), Field("b", "2*m", "")))
    with pytest.raises(ValueError, match=r"missing for \['b'\]"):
        layout.pack({"a": [1.0, 2.0]}, Dimensions(2, 1))
    with pytest.raises(LayoutError, match=r"unknown fields \['c'\]"):
        layout.pack({"a": [1.0, 2.0], "b": [1.0, 2.0], "c": 1.0}, Dimensions(2, 1))
    with pytest.raises(LayoutError, match=r"L\.b: 3 values for a field of 2") as caught:
        layout.pack({"a": [1.0, 2.0], "b": [1.0, 2.0, 3.0]}, Dimensions(2, 1))
    assert caught.value.field == "L.b"
    packed = layout.pack({"a": 5.0, "b": [[1.0, 2.0]]}, Dimensions(2, 1))
    assert packed.tolist() == [5.0, 5.0, 1.0, 2.0]


# ----------------------------------------------------------------------------- the packing


def test_a_packed_run_unpacks_to_the_run_values() -> None:
    """Each description array, unpacked by its declaration, holds the run's own values.

    Every named field holds its value (every optional part on, so that no field is only
    zeros), and packing the unpacked fields again gives the same array.
    """
    plant, controller = full_run()
    description = describe_loop(plant, controller)
    n, m, l = plant.n, plant.m, controller.l  # noqa: E741
    arm = packing.ARM_FLOATS.unpack(description.arm_floats, Dimensions(n, m))
    model = plant.arm.pinocchio_model
    assert np.array_equal(arm["gravity"], model.gravity.linear)
    for j in range(n):
        placement, inertia = model.jointPlacements[j + 1], model.inertias[j + 1]
        assert np.array_equal(arm["joint_rotation"][9 * j : 9 * j + 9], placement.rotation.ravel())
        assert np.array_equal(arm["joint_translation"][3 * j : 3 * j + 3], placement.translation)
        assert arm["body_mass"][j] == inertia.mass
        assert np.array_equal(arm["body_lever"][3 * j : 3 * j + 3], inertia.lever)
        assert np.array_equal(arm["body_inertia"][9 * j : 9 * j + 9], inertia.inertia.ravel())
        assert arm["armature"][j] == model.armature[j]
    tip = model.frames[plant.arm.tip_frame_id].placement
    assert np.array_equal(arm["tip_rotation"], tip.rotation.ravel())
    assert np.array_equal(arm["tip_translation"], tip.translation)

    motors, stops = plant.actuators, plant.stops
    assert stops is not None and motors.voltage_limit is not None
    plant_fields = packing.PLANT_FLOATS.unpack(description.plant_floats, Dimensions(n, m))
    expected: dict[str, Any] = {
        "torque_constant": motors.torque_constant,
        "resistance": motors.resistance,
        "back_emf": motors.back_emf,
        "inverse_inductance": 1.0 / motors.inductance,
        "damping_is_diagonal": 0.0,
        "damping": plant.damping.ravel(),
        "stops_present": 1.0,
        "stop_lower": stops.lower,
        "stop_upper": stops.upper,
        "stop_stiffness": stops.stiffness,
        "stop_damping": stops.damping,
        "voltage_limited": 1.0,
        "voltage_limit": motors.voltage_limit,
    }
    assert set(expected) == set(plant_fields)
    for name, value in expected.items():
        assert np.array_equal(plant_fields[name], np.ravel(value)), name

    spid = packing.SPID_FLOATS.unpack(description.controller.floats, Dimensions(n, m, l))
    gains, barrier = controller.gains, controller.limit_avoidance
    assert barrier is not None
    for name in packing.SPID_GAIN_SIZES:
        if name in spid:
            size = spid[name].size
            assert np.array_equal(spid[name], np.broadcast_to(getattr(gains, name), size)), name
    assert spid["saturation_gamma"] == 0.2 and spid["saturation_knee"] == 0.5
    assert np.array_equal(spid["theta_J_min"], controller.bounds.theta_J_min)
    assert np.array_equal(spid["theta_J_max"], controller.bounds.theta_J_max)
    assert spid["theta_K_min"] == controller.bounds.theta_K_min
    assert np.array_equal(spid["target"], controller.target)
    assert np.array_equal(spid["barrier_upper_edge"], barrier.upper - barrier.width)
    assert np.array_equal(spid["barrier_lower_edge"], barrier.lower + barrier.width)
    assert np.array_equal(spid["barrier_inverse_width"], 1.0 / barrier.width)
    assert np.array_equal(spid["barrier_strength"], barrier.strength)
    repacked = packing.SPID_FLOATS.pack(spid, Dimensions(n, m, l))
    assert np.array_equal(repacked, description.controller.floats)


# ----------------------------------------------------------------------------- the kernel


def test_the_compiled_kernel_computes_the_declared_spans(kernel: Any) -> None:
    """The kernel's compiled ``layout.hpp`` gives every field the declaration's span.

    For every layout, at several (n, m, l); an unknown layout is a KeyError.
    """
    for layout in packing.KERNEL_LAYOUTS:
        for dimensions in DIMENSIONS:
            size, fields = kernel.layout(layout.name, *dimensions)
            assert size == layout.size(dimensions)
            spans = layout.spans(dimensions)
            assert [name for name, _, _ in fields] == list(spans)
            for name, offset, count in fields:
                assert slice(offset, offset + count) == spans[name]
    with pytest.raises(KeyError, match="Nothing"):
        kernel.layout("Nothing", 1, 1, 1, 0)


def _swapped(layout: Layout, first: str, second: str) -> Layout:
    fields = list(layout.fields)
    i, j = layout.names.index(first), layout.names.index(second)
    fields[i], fields[j] = fields[j], fields[i]
    return dataclasses.replace(layout, fields=tuple(fields))


@pytest.mark.parametrize(
    ("constant", "first", "second"),
    [
        ("SPID_FLOATS", "K_v", "K_I"),
        ("SPID_FLOATS", "barrier_upper_edge", "barrier_lower_edge"),
        ("PLANT_FLOATS", "resistance", "back_emf"),
        ("ARM_FLOATS", "joint_translation", "body_lever"),
    ],
)
def test_a_packing_permuted_against_the_compiled_header_fails_the_self_test(
    kernel: Any, monkeypatch: pytest.MonkeyPatch, constant: str, first: str, second: str
) -> None:
    """A packing that disagrees with the compiled header fails the kernel's self-test.

    Two same-sized fields swapped in the Python declaration only (the kernel keeps the header
    it was built from): the kernel reads the wrong values, its self-test refuses the run, and
    ``auto`` falls back to the Python path saying why. Unswapped, the self-test passes.
    """
    plant, controller = full_run()
    CompiledLoop(kernel, describe_loop(plant, controller)).check_against(plant, controller)
    monkeypatch.setattr(packing, constant, _swapped(getattr(packing, constant), first, second))
    loop = CompiledLoop(kernel, describe_loop(plant, controller))  # same sizes: accepted
    with pytest.raises(NotCompiledError, match="differs from the Python one"):
        loop.check_against(plant, controller)
    choice = choose_backend(plant, controller, SimulationSettings(backend="auto"))
    assert choice.loop is None and choice.record.name == "python"
    assert "differs from the Python one" in choice.record.reason


def test_the_cache_key_follows_the_declaration(monkeypatch: pytest.MonkeyPatch) -> None:
    """A changed declaration changes the generated header, hence the cache key (a rebuild).

    The same declaration gives the same key.
    """
    tools = build.Toolchain("c++", "c++ 1", "/py", "/pin", "/eigen", "/lib", "3.0")
    original = build.kernel_sources()
    key = build.cache_key(tools, original)
    assert build.cache_key(tools, build.kernel_sources()) == key
    swapped = _swapped(packing.PLANT_FLOATS, "resistance", "back_emf")
    monkeypatch.setattr(
        packing, "KERNEL_LAYOUTS", (packing.ARM_FLOATS, swapped, packing.SPID_FLOATS)
    )
    sources = build.kernel_sources()
    assert sources[build.LAYOUT_HEADER] != original[build.LAYOUT_HEADER]
    assert build.cache_key(tools, sources) != key


# ----------------------------------------------------------------------------- the sources


def test_the_package_data_ships_every_file_the_build_reads() -> None:
    """The package data ships every file the kernel's build reads.

    pyproject's package-data globs for rled_control.compiled match every file of the kernel
    folder, and the build reads exactly those files (plus the generated header), so a
    non-editable install can compile the kernel.
    """
    config = tomllib.loads((REPO / "pyproject.toml").read_text())
    globs = config["tool"]["setuptools"]["package-data"]["rled_control.compiled"]
    package = build.KERNEL_DIR.parent
    shipped = {path for pattern in globs for path in package.glob(pattern) if path.is_file()}
    on_disk = {
        path
        for path in build.KERNEL_DIR.rglob("*")
        if path.is_file() and "__pycache__" not in path.parts
    }
    assert on_disk, "the kernel folder is empty"
    assert on_disk <= shipped, f"not shipped: {sorted(map(str, on_disk - shipped))}"
    read = set(build.kernel_sources()) - {build.LAYOUT_HEADER}
    assert read == {path.name for path in on_disk}
    assert build.KERNEL_SOURCE in on_disk


@dataclasses.dataclass(frozen=True, eq=False)
class _GainsWithANewOne(SPIDGains):
    """SP-ID's gains with one the kernel does not know (a gain added to SPIDGains later)."""

    K_new: float = 1.0


def test_a_gain_the_kernel_does_not_know_is_refused_and_left_out_of_the_layout(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A gain the kernel does not implement is left out of the layout and refused by name.

    A gain of SPIDGains without a size in SPID_GAIN_SIZES has no field, and describing a
    controller with it raises NotCompiledError naming it (the run falls back to Python).
    """
    monkeypatch.setattr(packing, "SPIDGains", _GainsWithANewOne)
    assert "K_new" not in packing.spid_floats().names
    plant, controller = full_run()
    controller._gains = _GainsWithANewOne(**{  # type: ignore[misc]
        f.name: getattr(controller.gains, f.name) for f in dataclasses.fields(SPIDGains)
    })  # fmt: skip
    with pytest.raises(NotCompiledError, match=r"the SP-ID gains \['K_new'\] are not compiled"):
        describe_loop(plant, controller)
