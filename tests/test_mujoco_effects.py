"""The unmodelled motor effects of the MuJoCo engine (issue 21), each changing what it should.

Cogging is a torque ripple of the stated period and amplitude; LuGre friction holds a joint
below its breakaway torque; the thermal drift heats the winding by R(T) I² and SP-ID's R̂
follows the rising resistance; bad settings are refused with their YAML path.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from rled_control.errors import ConfigError  # noqa: E402
from rled_control.plant.mujoco_model import (  # noqa: E402
    COPPER_TEMPERATURE_COEFFICIENT,
    MotorEffects,
)
from rled_control.plant.mujoco_plant import MuJoCoPlant  # noqa: E402
from rled_control.scenario import Scenario  # noqa: E402
from rled_control.scenario.engine import with_engine  # noqa: E402
from rled_control.scenario.running import simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper_case1.yaml"


def _data(**changes) -> dict:
    data = Scenario.from_yaml_text(CONFIG.read_text(), base_dir=CONFIG.parent).model_dump(
        mode="json"
    )
    data["simulation"]["mode"] = "sampled"
    data.update(changes)
    return data


def _resolved(gravity=None):
    data = _data()
    if gravity is not None:
        data["robot"]["gravity"] = gravity
    return Scenario.from_dict(data).resolve()


def test_cogging_is_a_ripple_of_the_stated_period_and_amplitude():
    """At constant current and rest, the joint torque is K I + N A sin(p N q + φ).

    The torque is recovered from MuJoCo's q̈ with the arm's own M(q) and g(q) (Pinocchio), on
    a grid of q over two cogging periods of joint 1: a ripple of amplitude N A (the motor's
    A through a gear N) and period 2π / (p N) in the joint angle.
    """
    resolved = _resolved()
    arm, motors, damping = resolved.arm, resolved.actuators, resolved.damping
    amplitude, poles, phase, gear = (
        np.array([0.5, 0.2]),
        np.array([6, 4]),
        np.array([0.3, -1.0]),
        np.array([3.0, 2.0]),
    )
    effects = MotorEffects.from_values(
        {
            "cogging": {"amplitude": amplitude, "poles": poles, "phase": phase},
            "gear_ratio": gear,
        },
        2,
    )
    plant = MuJoCoPlant(arm, motors, damping, contacts=False, effects=effects)
    plain = MuJoCoPlant(arm, motors, damping, contacts=False, effects=None)
    current = np.array([1.5, -0.7])
    period = 2 * np.pi / (poles[0] * gear[0])
    ripples = []
    for q1 in np.linspace(0.0, 2 * period, 41):
        q = np.array([q1, 0.4])
        state = np.concatenate((q, np.zeros(2), current))
        qdd = plant.derivative(0.0, state, np.zeros(2))[2:4]
        torque = arm.mass_matrix(q) @ qdd + arm.gravity_torque(q)
        ripples.append(torque - motors.torque_constant * current)
        expected = gear * amplitude * np.sin(poles * gear * q + phase)
        np.testing.assert_allclose(torque - motors.torque_constant * current, expected, atol=1e-7)
        # without the effect there is no ripple (the motor torque is K I exactly)
        plain_qdd = plain.derivative(0.0, state, np.zeros(2))[2:4]
        plain_torque = arm.mass_matrix(q) @ plain_qdd + arm.gravity_torque(q)
        np.testing.assert_allclose(plain_torque, motors.torque_constant * current, atol=1e-7)
    ripple = np.array(ripples)[:, 0]
    assert np.ptp(ripple) == pytest.approx(2 * gear[0] * amplitude[0], rel=0.02)
    np.testing.assert_allclose(ripple[:21], ripple[20:], atol=1e-7)  # periodic in `period`


def _hold(plant: MuJoCoPlant, torque: float, motors, seconds: float = 1.0) -> float:
    """How far joint 1 moves in ``seconds`` with joint torque ``torque`` (current held)."""
    current = np.array([torque / motors.torque_constant[0], 0.0])
    state = np.concatenate((np.array([0.3, 0.5]), np.zeros(2), current))
    plant.begin(state)
    voltage = motors.resistance * current  # holds the current while the joint is at rest
    for k in range(int(round(seconds * 1000))):
        state = plant.advance(k * 1e-3, state, voltage, 1e-3)
    return abs(float(state[0]) - 0.3)


def test_lugre_stiction_holds_a_joint_below_breakaway():
    """Below the static friction the joint stays (bristles only); above it, it slides.

    Gravity along the joint axes, so that the motor torque is the only load.
    """
    resolved = _resolved(gravity=[0.0, 0.0, -9.81])
    arm, motors, damping = resolved.arm, resolved.actuators, resolved.damping
    lugre = {"stiffness": 1e4, "damping": 50.0, "coulomb": 1.5, "static": 2.0, "stribeck": 0.05}
    sticky = MuJoCoPlant(
        arm, motors, damping, contacts=False, effects=MotorEffects.from_values({"lugre": lugre}, 2)
    )
    smooth = MuJoCoPlant(arm, motors, damping, contacts=False)
    below, above = 0.75 * lugre["static"], 1.5 * lugre["static"]  # [N·m]
    held = _hold(sticky, below, motors)
    assert held < 10 * below / lugre["stiffness"]  # the bristles' deflection, no sliding
    assert _hold(smooth, below, motors) > 100 * held  # without friction the same torque moves it
    assert _hold(sticky, above, motors) > 0.05  # [rad] past breakaway it slides


@pytest.mark.slow
def test_thermal_drift_heats_by_i2r_and_spid_r_hat_follows():
    """The winding heats by R(T) I², R rises with it, and SP-ID's R̂ follows R.

    The paper's case 1 holds its target against gravity with about 4.3 A in motor 1. The
    winding's temperature rise is integrated here from the recorded currents (C dT/dt =
    R (1 + α T) I² − T / R_th) and must be MuJoCo's; SP-ID's R̂₁ (L_R raised to 10 so that
    it adapts within the 5 s) ends near the heated R(T), well above where it ends without the
    effect.
    """
    thermal = {"resistance": 0.2, "capacitance": 1.0}  # [K/W], [J/K]: 0.2 s, ~55 K at 4.3 A
    data = with_engine(_data(horizon=5.0), "mujoco")
    data["controller"]["gains"]["L_R"] = 10.0
    cold = simulate(Scenario.from_dict(data), progress=False)
    hot_data = copy.deepcopy(data)
    hot_data["plant"]["effects"] = {"thermal": thermal}
    hot = simulate(Scenario.from_dict(hot_data), progress=False)
    engine = hot.metadata["engine"]
    assert engine["effects"] == ["thermal"]
    rise = np.zeros(2)
    resistance = np.array([15.0, 15.0])  # [Ω] the paper's R at the reference temperature
    alpha = COPPER_TEMPERATURE_COEFFICIENT
    for k in range(hot.t.size - 1):
        h = (hot.t[k + 1] - hot.t[k]) / 10
        for _ in range(10):  # the current is held over a sample: Euler on a 0.1 ms grid
            heating = resistance * (1 + alpha * rise) * hot.I[k] ** 2
            rise = rise + h * (heating - rise / thermal["resistance"]) / thermal["capacitance"]
    np.testing.assert_allclose(engine["final_temperature_rise"], rise, rtol=1e-3)
    assert rise[0] > 40.0  # [K] motor 1 carries the load
    hot_resistance = resistance[0] * (1 + alpha * rise[0])  # R(T) at the end
    r_hat_hot = hot.estimates["theta_R"][-1, 0]
    r_hat_cold = cold.estimates["theta_R"][-1, 0]
    drift = hot_resistance - resistance[0]
    assert abs(r_hat_hot - hot_resistance) < 0.25 * drift
    assert r_hat_hot - r_hat_cold > 0.7 * drift
    assert "final_temperature_rise" not in cold.metadata["engine"]


BAD_SETTINGS = [
    ({"engine": "bullet"}, "plant.engine", "'pinocchio' or 'mujoco'"),
    ({"timestep": -1}, "plant.timestep", "> 0"),
    ({"timestep": 0.01}, "plant.timestep", "period"),
    ({"integrator": "rk45"}, "plant.integrator", "'RK4'"),
    ({"contacts": "maybe"}, "plant.contacts", "true or false"),
    ({"effects": {"backlash": 0.1}}, "plant.effects.backlash", "valid keys"),
    ({"effects": {"armature": [1, 2, 3]}}, "plant.effects.armature", "one per joint; got 3"),
    ({"effects": {"gear_ratio": 0}}, "plant.effects.gear_ratio", "> 0"),
    (
        {"effects": {"cogging": {"amplitude": 0.1, "poles": 6, "phase": "abc"}}},
        "plant.effects.cogging.phase",
        "a number (used for every joint) or a list of numbers, got 'abc'",
    ),
    (
        {"effects": {"cogging": {"amplitude": 0.1, "poles": 6, "phase": [0.1, "x"]}}},
        "plant.effects.cogging.phase[1]",
        "expected a number, got 'x'",
    ),
    (
        {"effects": {"cogging": {"amplitude": 0.1, "poles": 6.5}}},
        "plant.effects.cogging.poles",
        "whole numbers",
    ),
    ({"effects": {"cogging": {"poles": 6}}}, "plant.effects.cogging.amplitude", "missing"),
    (
        {"effects": {"thermal": {"resistance": 2.0}}},
        "plant.effects.thermal.capacitance",
        "missing",
    ),
    (
        {"effects": {"thermal": {"resistance": 2.0, "capacitance": 1.0, "ambient": "hot"}}},
        "plant.effects.thermal.ambient",
        "a number",
    ),
    (
        {"effects": {"lugre": {"stiffness": 1e4, "coulomb": 1.0, "static": 0.5, "stribeck": 0.1}}},
        "plant.effects.lugre.static",
        "Coulomb friction (coulomb = [1.0, 1.0] N·m)",
    ),
]


@pytest.mark.parametrize(("plant", "path", "says"), BAD_SETTINGS)
def test_bad_engine_settings_refused_with_their_yaml_path(plant, path, says):
    """Each bad ``plant`` setting is a ConfigError at its own path, saying what is valid."""
    data = with_engine(_data(horizon=1.0), "mujoco")
    data["plant"].update(plant)
    with pytest.raises(ConfigError) as caught:
        Scenario.from_dict(data).resolve()
    assert caught.value.path == path
    assert says in caught.value.message


def test_compiled_backend_refused_with_mujoco():
    """``simulation.backend: compiled`` holds the Pinocchio plant only: refused by path."""
    data = with_engine(_data(horizon=1.0), "mujoco")
    data["simulation"]["backend"] = "compiled"
    with pytest.raises(ConfigError) as caught:
        Scenario.from_dict(data).resolve()
    assert caught.value.path == "simulation.backend"


def test_effect_defaults_are_the_documented_ones():
    """Omitted optional effect values take their documented defaults, in YAML and in Python."""
    effects = MotorEffects.from_values(
        {
            "thermal": {"resistance": 1.0, "capacitance": 2.0},
            "cogging": {"amplitude": 0.1, "poles": 4},
        },
        2,
    )
    assert effects.thermal is not None and effects.cogging is not None
    np.testing.assert_array_equal(effects.thermal.coefficient, COPPER_TEMPERATURE_COEFFICIENT)
    assert effects.thermal.reference == effects.thermal.ambient == 25.0
    np.testing.assert_array_equal(effects.cogging.phase, 0.0)
    data = with_engine(_data(horizon=1.0), "mujoco")
    data["plant"]["effects"] = {"cogging": {"amplitude": 0.1, "poles": 4, "phase": -0.5}}
    section = Scenario.from_dict(data).plant
    assert section is not None and section.effects is not None
    assert section.effects.cogging is not None and section.effects.cogging.phase == -0.5
