r"""The RLED plant on MuJoCo: its arm, its ``dcmotor`` actuators, joint limits and self-contact.

:class:`MuJoCoPlant` is a second engine for the truth. It is an
:class:`~rled_control.plant.rled_plant.RLEDPlant` (same state ``[q, q̇, I]``, same
:meth:`measure`, same record) whose motion comes from MuJoCo: the model of
:func:`~rled_control.plant.mujoco_model.build_mujoco_model` (the URDF through MuJoCo's importer,
one ``dcmotor`` a joint), stepped by MuJoCo's integrator at its own time step. It adds what the
RLED model leaves out: joint limits as constraints, self-contact from the URDF's collision
geometry, and the optional motor effects (:class:`~rled_control.plant.mujoco_model.MotorEffects`).

Two ways to use it:

* :meth:`advance` (what the sampled-data loop calls): hold the voltage over one controller
  period and let MuJoCo step; MuJoCo's state beyond ``[q, q̇, I]`` (winding temperature, LuGre
  bristles, the contact solver's warm start) is kept from one call to the next as long as the
  state handed in is the one the previous call returned. Each step is watched for contact:
  :meth:`report` gives the first contact (time, link pairs, force), the peak contact force, the
  deepest penetration and the time in contact, and the motor temperatures.
* :meth:`derivative` (for checks): the state derivative at a state, with MuJoCo's ``mj_forward``
  on a copy of the model whose time step is :data:`DERIVATIVE_TIMESTEP`. MuJoCo's ``dcmotor``
  integrates its current exactly over a step and applies the torque of the current at the end
  of the step; with a tiny step that is the current of the state. It includes the constraint
  forces (limits, contacts) active at that state and the extra states at their initial values.

The continuous mode of :func:`~rled_control.simulation.run.run_closed_loop` is not available on
this engine: MuJoCo steps its own plant with its own integrator and contact solver, which an
adaptive ODE solver cannot take as a right-hand side.
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from rled_control.plant.mujoco_model import (
    MotorEffects,
    MuJoCoModel,
    build_mujoco_model,
    import_mujoco,
)
from rled_control.plant.rled_plant import RLEDPlant

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.plant.actuators import Actuators

__all__ = ["DEFAULT_TIMESTEP", "DERIVATIVE_TIMESTEP", "PENETRATION_TOLERANCE", "MuJoCoPlant"]

#: MuJoCo's time step unless the scenario gives one (``plant.timestep``) [s].
DEFAULT_TIMESTEP = 1e-4
#: The time step of :meth:`MuJoCoPlant.derivative`'s model copy [s] (see the module docstring).
DERIVATIVE_TIMESTEP = 1e-12
#: The deepest penetration of two links that still counts as contact, not interpenetration [m].
#: MuJoCo's contacts are soft: bodies pressed together overlap a little (about 1 mm at the
#: impact of an arm driven into itself, :data:`~rled_control.plant.mujoco_model.CONTACT_TIMECONST`),
#: while a link passing through another overlaps by its thickness (centimetres). The report's
#: ``interpenetration`` is ``max_penetration > PENETRATION_TOLERANCE``.
PENETRATION_TOLERANCE = 3e-3


class MuJoCoPlant(RLEDPlant):
    """The RLED arm simulated by MuJoCo (module docstring).

    Args:
        arm: the true arm (its URDF goes through MuJoCo's importer).
        actuators: the true motors (L, R, K_N, K_E; the voltage limit clips the input).
        damping: viscous damping B, diagonal.  # [N·m·s/rad]
        limits: joint limits as MuJoCo constraints (at the URDF's finite limits).
        contacts: self-contact from the URDF's collision geometry.
        timestep: MuJoCo's step.  # [s]
        integrator: MuJoCo's integrator (``Euler``, ``RK4``, ``implicit``, ``implicitfast``).
        effects: the unmodelled motor effects, or ``None`` for none.
        ignored_pairs: URDF link pairs that never collide.

    Raises:
        MuJoCoUnavailableError: ``mujoco`` is not installed.
        InvalidParameterError: bad motors, damping (also: not diagonal), step or integrator.
    """

    #: which engine computes the plant (``plant.engine`` of a scenario)
    engine = "mujoco"

    def __init__(
        self,
        arm: ArmModel,
        actuators: Actuators,
        damping: ArrayLike,
        *,
        limits: bool = False,
        contacts: bool = True,
        timestep: float = DEFAULT_TIMESTEP,
        integrator: str = "RK4",
        effects: MotorEffects | None = None,
        ignored_pairs: tuple[tuple[str, str], ...] = (),
    ) -> None:
        super().__init__(arm, actuators, damping)
        self._mujoco = import_mujoco()
        self.built: MuJoCoModel = build_mujoco_model(
            arm,
            actuators,
            damping,
            limits=limits,
            contacts=contacts,
            timestep=timestep,
            integrator=integrator,
            effects=effects,
            ignored_pairs=ignored_pairs,
        )
        self.limits = bool(limits)
        self.contacts = bool(contacts)
        self.timestep = float(timestep)
        self.integrator = integrator
        self.effects = self.built.effects
        self._model = self.built.model
        self._data = self._mujoco.MjData(self._model)
        self._probe_model = copy.copy(self._model)
        self._probe_model.opt.timestep = DERIVATIVE_TIMESTEP
        self._probe_data = self._mujoco.MjData(self._probe_model)
        self._scale = self.built.current_scale
        self._qpos, self._dof, self._current = self.built.qpos, self.built.dof, self.built.current
        self._thermal = [
            int(self._model.actuator_actadr[k])
            for k in range(self._model.nu)
            if self.effects.thermal is not None
        ]
        # each step is watched for contact only where a pair of geoms may touch
        self._watch_contacts = self.contacts and self.built.contact_pairs > 0
        self._last: np.ndarray | None = None
        self._force = np.zeros(6)
        self.begin(np.zeros(3 * self.n))

    @property
    def model(self) -> Any:
        """The compiled ``mujoco.MjModel``."""
        return self._model

    @property
    def data(self) -> Any:
        """The ``mujoco.MjData`` :meth:`advance` steps."""
        return self._data

    # ------------------------------------------------------------------ state transfer
    def _load(self, data: Any, state: np.ndarray) -> None:
        n = self.n
        data.qpos[self._qpos] = state[:n]
        data.qvel[self._dof] = state[n : 2 * n]
        data.act[self._current] = self._scale * state[2 * n :]

    def _state(self) -> np.ndarray:
        d = self._data
        return np.concatenate(
            (d.qpos[self._qpos], d.qvel[self._dof], d.act[self._current] / self._scale)
        )

    def begin(self, state: ArrayLike) -> None:
        """Start a run at ``state`` ``[q, q̇, I]``, the contact log empty.

        MuJoCo's extra states start at their initial values: the winding at the ambient
        temperature, the bristles relaxed.
        """
        x = self._check("state", state, (3 * self.n,))
        self._mujoco.mj_resetData(self._model, self._data)
        self._load(self._data, x)
        self._mujoco.mj_forward(self._model, self._data)
        self._last = x.copy()
        self._first_contact: dict[str, Any] | None = None
        self._peak_force = 0.0
        self._deepest = 0.0
        self._contact_step_time = 0.0
        self._last_contact: dict[str, Any] | None = None
        self._steps = 0
        self._peak_temperature = np.zeros(self.n)

    # ------------------------------------------------------------------ the dynamics
    def derivative(self, t: float, state: ArrayLike, u: ArrayLike) -> np.ndarray:
        """``[q̇, q̈, İ]`` at ``state`` under ``u`` from MuJoCo's ``mj_forward`` (module docstring).

        Raises:
            InvalidParameterError: ``state`` or ``u`` has the wrong shape.
        """
        x = self._check("state", state, (3 * self.n,))
        voltage = self._check("u", u, (self.n,))
        model, data = self._probe_model, self._probe_data
        self._mujoco.mj_resetData(model, data)
        self._load(data, x)
        data.ctrl[:] = self._scale * voltage
        self._mujoco.mj_forward(model, data)
        n = self.n
        out = np.empty(3 * n)
        out[:n] = x[n : 2 * n]
        out[n : 2 * n] = data.qacc[self._dof]
        out[2 * n :] = data.act_dot[self._current] / self._scale
        return out

    def advance(self, t: float, state: ArrayLike, u: ArrayLike, duration: float) -> np.ndarray:
        """The state after ``duration`` seconds of MuJoCo steps with ``u`` held.

        The steps are :attr:`timestep` long, shortened evenly when ``duration`` is not a whole
        number of them (the last sample of a horizon). When ``state`` is not the one the last
        call returned, q, q̇ and I are loaded from it (the extra states stay).

        Args:
            t: the time at the start. [s]
            state: ``[q, q̇, I]`` (3n,).
            u: the armature voltages held (n,), applied as given. [V]
            duration: how long. [s]

        Returns:
            The new state (3n,).
        """
        mujoco, model, data = self._mujoco, self._model, self._data
        x = np.asarray(state, dtype=float)
        if self._last is None or not np.array_equal(x, self._last):
            self._load(data, self._check("state", x, (3 * self.n,)))
        data.ctrl[:] = self._scale * np.asarray(u, dtype=float)
        data.time = float(t)
        steps = max(1, int(round(duration / self.timestep)))
        step = duration / steps
        odd = not math.isclose(step, self.timestep, rel_tol=1e-9)
        if odd:
            model.opt.timestep = step
        try:
            if self._watch_contacts:
                for _ in range(steps):
                    mujoco.mj_step(model, data)
                    if data.ncon:
                        self._observe_contacts(step)
            else:  # nothing can touch: MuJoCo takes the steps in one call
                mujoco.mj_step(model, data, steps)
        finally:
            if odd:
                model.opt.timestep = self.timestep
        self._steps += steps
        if self._watch_contacts:
            self._last_contact = self._contact_now() if data.ncon else None
        if self._thermal:
            temperature = data.act[self._thermal]
            np.maximum(self._peak_temperature, temperature, out=self._peak_temperature)
        result = self._state()
        self._last = result.copy()
        return result

    def _contacts(self) -> tuple[float, float, list[tuple[str, str]]]:
        """The total normal force [N], the deepest penetration [m] and the link pairs now."""
        mujoco, model, data = self._mujoco, self._model, self._data
        total = 0.0
        deepest = 0.0
        pairs: list[tuple[str, str]] = []
        for i in range(data.ncon):
            contact = data.contact[i]
            mujoco.mj_contactForce(model, data, i, self._force)
            total += abs(float(self._force[0]))
            deepest = max(deepest, -float(contact.dist))
            links = (self.built.geom_links[contact.geom1], self.built.geom_links[contact.geom2])
            if links not in pairs:
                pairs.append(links)
        return total, deepest, pairs

    def _contact_now(self) -> dict[str, Any]:
        total, deepest, pairs = self._contacts()
        return {
            "time": float(self._data.time),
            "pairs": [list(pair) for pair in pairs],
            "normal_force": total,
            "penetration": deepest,
        }

    def _observe_contacts(self, step: float) -> None:
        data = self._data
        total, deepest, pairs = self._contacts()
        self._peak_force = max(self._peak_force, total)
        self._deepest = max(self._deepest, deepest)
        if self._first_contact is None:
            self._first_contact = {
                "time": float(data.time),
                "pairs": [list(pair) for pair in pairs],
                "normal_force": total,
            }
        self._contact_step_time += step

    # ------------------------------------------------------------------ what MuJoCo adds
    def report(self) -> dict[str, Any]:
        """What MuJoCo adds to a run since :meth:`begin`, JSON-able.

        Keys: ``engine``, ``timestep`` [s], ``integrator``, ``limits``, ``contacts``,
        ``contact_pairs`` (geom pairs that may collide), ``effects`` (names),
        ``stripped_effort_limits`` ({joint: N·m}), ``first_contact`` (``None`` or {time [s],
        pairs of URDF links, normal_force [N]}), ``final_contact`` (the contact at the end of
        the run: ``None`` or {time, pairs, normal_force, penetration [m]}),
        ``peak_contact_force`` [N], ``max_penetration`` [m], ``penetration_tolerance`` [m]
        (:data:`PENETRATION_TOLERANCE`), ``interpenetration`` (``max_penetration`` above it),
        ``contact_time`` [s] and, with the thermal effect, ``peak_temperature_rise`` and
        ``final_temperature_rise`` [K] per joint.
        """
        report: dict[str, Any] = {
            "engine": self.engine,
            "timestep": self.timestep,
            "integrator": self.integrator,
            "limits": self.limits,
            "contacts": self.contacts,
            "contact_pairs": self.built.contact_pairs,
            "effects": list(self.effects.names),
            "stripped_effort_limits": dict(self.built.stripped_effort_limits),
            "first_contact": self._first_contact,
            "final_contact": self._last_contact,
            "peak_contact_force": self._peak_force,
            "max_penetration": self._deepest,
            "penetration_tolerance": PENETRATION_TOLERANCE,
            "interpenetration": self._deepest > PENETRATION_TOLERANCE,
            "contact_time": self._contact_step_time,
        }
        if self._thermal:
            report["peak_temperature_rise"] = self._peak_temperature.tolist()
            report["final_temperature_rise"] = self._data.act[self._thermal].tolist()
        return report

    def temperature_rise(self) -> np.ndarray:
        """The windings' temperature above ambient now (zeros without the thermal effect) [K]."""
        if not self._thermal:
            return np.zeros(self.n)
        return np.array(self._data.act[self._thermal])

    def __repr__(self) -> str:
        return (
            f"MuJoCoPlant(n={self.n}, joints={tuple(self.arm.joint_names)}, "
            f"timestep={self.timestep!r}, integrator={self.integrator!r}, "
            f"limits={self.limits}, contacts={self.contacts}, effects={self.effects.names})"
        )
