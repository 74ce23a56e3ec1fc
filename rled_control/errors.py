"""Exceptions of rled-control.

Every exception derives from :class:`RLEDControlError` and from the built-in exception a caller
would naturally catch (``KeyError`` for an unknown name, ``ValueError`` for a bad value,
``FileNotFoundError`` for a missing file), as python-control does. Each carries the data that
explains it as attributes, and its message names what was wrong and what is valid.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any


class RLEDControlError(Exception):
    """Base class of every error raised by rled-control."""


class RLEDControlWarning(Warning):
    """Base class of every warning issued by rled-control."""


class _MessageKeyError(KeyError):
    """A ``KeyError`` whose ``str`` is its message, not the repr of its key."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def _listing(names: Iterable[str], limit: int = 60) -> str:
    names = list(names)
    shown = ", ".join(repr(n) for n in names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return f"[{shown}]"


class UrdfNotFoundError(RLEDControlError, FileNotFoundError):
    """The URDF file does not exist, or the path names a folder (``reason`` says which)."""

    def __init__(self, path: str, reason: str = "not found") -> None:
        self.path = path
        self.reason = reason
        if reason == "not found":
            super().__init__(f"URDF file not found: '{path}'")
        else:
            super().__init__(f"URDF file '{path}': {reason}")


class UrdfParseError(RLEDControlError, ValueError):
    """The URDF could not be parsed; carries the parser's own message."""

    def __init__(self, path: str, parser_message: str) -> None:
        self.path = path
        self.parser_message = parser_message
        super().__init__(f"malformed URDF '{path}': {parser_message}")


class UrdfDoctypeError(UrdfParseError):
    """A URDF whose ``<!DOCTYPE>`` declares entities or attributes, or names an external DTD.

    Pinocchio's URDF reader (urdfdom, on TinyXML2) reads no DTD: ``&name;`` stays literal
    text and no declared default attribute is applied, while an XML reader applies them, so
    the same file would name different joints and links to the dynamics and to the
    structure; entity expansion is also how an XML bomb grows. Such a file is refused before
    either reader sees it.

    Attributes:
        line: the line of the ``<!DOCTYPE>`` or of its first declaration.
        declaration: what the DOCTYPE holds: ``"entity"``, ``"parameter entity"``,
            ``"attribute list"``, ``"element"``, ``"notation"``, ``"external DTD"`` or
            ``"internal subset"`` (a subset with no declaration before an error).
        name: the entity's, element's or notation's name, or the external DTD's address.
    """

    def __init__(self, path: str, line: int, declaration: str, name: str) -> None:
        self.line = line
        self.declaration = declaration
        self.name = name
        if declaration in ("entity", "parameter entity"):
            reference = f"'&{name};'" if declaration == "entity" else f"'%{name};'"
            what = f"declares the XML {declaration} '{name}'"
            fix = f"write its text out where {reference} is used and remove the declaration"
        elif declaration == "external DTD":
            what = f"names the external DTD '{name}'"
            fix = "remove the DOCTYPE"
        elif declaration == "attribute list":
            what = f"declares an XML attribute list for <{name}>"
            fix = "write the attributes on the elements and remove the declaration"
        elif declaration == "internal subset":
            what = "has an internal DTD subset ([...])"
            fix = "remove it"
        else:
            what = f"declares the XML {declaration} '{name}'"
            fix = "remove the declaration"
        super().__init__(
            path,
            f"line {line}: its <!DOCTYPE> {what}; a URDF with DTD declarations is refused "
            "(Pinocchio's URDF reader ignores them, an XML reader applies them: the two would "
            f"read different names and values); {fix}",
        )


class UnknownFrameError(RLEDControlError, _MessageKeyError):
    """A frame name (tip) is not in the model; lists the valid frames."""

    def __init__(self, name: str, available: Sequence[str], what: str = "frame") -> None:
        self.name = name
        self.available = tuple(available)
        super().__init__(
            f"{what} '{name}' does not exist in the model. "
            f"Available frame names: {_listing(self.available)}"
        )


class UnknownJointError(RLEDControlError, _MessageKeyError):
    """A joint name is not in the model; lists the valid joints."""

    def __init__(self, name: str, available: Sequence[str], what: str = "joint") -> None:
        self.name = name
        self.available = tuple(available)
        super().__init__(
            f"{what} '{name}' does not exist in the model. "
            f"Available joint names: {_listing(self.available)}"
        )


class InvalidTaskAxesError(RLEDControlError, ValueError):
    """Task axes are not a non-empty, duplicate-free subset of 'xyz', or exceed the DOF."""

    def __init__(self, task_axes: str, reason: str) -> None:
        self.task_axes = task_axes
        self.reason = reason
        super().__init__(f"invalid task axes '{task_axes}': {reason}")


class MeshNotFoundError(RLEDControlError, FileNotFoundError):
    """A visual or collision mesh referenced by the URDF could not be resolved."""

    def __init__(self, mesh_uri: str, searched: Sequence[str]) -> None:
        self.mesh_uri = mesh_uri
        self.searched = tuple(searched)
        super().__init__(
            f"mesh '{mesh_uri}' could not be resolved; package_dirs searched: "
            f"{_listing(self.searched)}. Pass package_dirs=[...] pointing at the folder that "
            "contains the package (dynamics and kinematics do not need meshes)."
        )


class MeshFileError(RLEDControlError, ValueError):
    """A URDF mesh file exists but is not a mesh (coal's assimp loader cannot read it).

    Attributes:
        link: the URDF link whose ``<visual>`` or ``<collision>`` names the mesh.
        kind: ``"visual"`` or ``"collision"``.
        mesh_uri: the ``filename`` as the URDF writes it.
        path: the file it resolves to.
        reason: the loader's message.
    """

    #: What a mesh file may be, for the message.
    VALID = (
        "a mesh file assimp reads, e.g. .stl, .dae (COLLADA), .obj, .ply; the viewer draws "
        ".stl, .dae and .obj"
    )

    def __init__(self, link: str, kind: str, mesh_uri: str, path: str, reason: str) -> None:
        self.link = link
        self.kind = kind
        self.mesh_uri = mesh_uri
        self.path = path
        self.reason = reason
        super().__init__(
            f"link '{link}': {kind} mesh '{mesh_uri}' ({path}) is not a mesh file the loader "
            f"can read ({reason}); expected {self.VALID}"
        )


class InvalidParameterError(RLEDControlError, ValueError):
    """A physical parameter, gain or estimate has the wrong sign, shape or value."""

    def __init__(self, name: str, value: Any, requirement: str) -> None:
        self.name = name
        self.value = value
        self.requirement = requirement
        super().__init__(f"invalid {name} = {value!r}: {requirement}")


class SampleCountError(InvalidParameterError):
    """A run's horizon and rate give more samples than a run can count (int64 counters).

    Its ``name`` is ``"horizon"``; the message gives the count, the bound and both ways to
    fit (see :func:`rled_control.integration.settings.check_sample_counts`).

    Attributes:
        horizon: the horizon [s].
        rate_name: the setting of the rate, ``"output_rate"`` or ``"sample_rate"``.
        rate: its value [Hz].
        samples: horizon × rate, the samples it would count.
        max_samples: the bound on a count.
        max_horizon: the longest horizon at this rate [s].
        max_rate: the highest rate at this horizon [Hz].
    """

    def __init__(
        self,
        *,
        horizon: float,
        rate_name: str,
        rate: float,
        samples: float,
        max_samples: int,
    ) -> None:
        self.horizon = horizon
        self.rate_name = rate_name
        self.rate = rate
        self.samples = samples
        self.max_samples = max_samples
        self.max_horizon = max_samples / rate
        self.max_rate = max_samples / horizon
        what = "output samples" if rate_name == "output_rate" else "controller samples"
        count = f"{samples:.3g}" if math.isfinite(samples) else "more than 1.8e+308 (an overflow)"
        super().__init__(
            "horizon",
            horizon,
            f"{horizon:g} s at {rate_name} {rate:g} Hz is {count} {what}; a run counts "
            f"at most 2^62 = {max_samples:.3g} samples (int64 counters): a horizon of at "
            f"most {self.max_horizon:.3g} s at this rate, or {rate_name} at most "
            f"{self.max_rate:.3g} Hz at this horizon",
        )


class OutsideBoundsError(InvalidParameterError):
    """One entry of a value lies outside a bound it must respect.

    Raised for an initial estimate outside its projection bounds (paper eqs. 14-15) and for a
    lower bound that is not below its upper bound. Besides the message it carries the entry,
    so a caller (the scenario layer) can name the offending config key.

    Attributes:
        name: the value (``theta_J``, ``theta_K``, ``theta_J_min``).
        index: the offending entry's index.
        entry: the offending entry's name (a kinematic parameter), or ``None``.
        entry_value: the entry's value.
        bound_name: the bound it violates (``theta_J_max``, ``theta_K_min``, ...).
        bound: that bound's value at the same entry.
    """

    def __init__(
        self,
        name: str,
        value: Any,
        requirement: str,
        *,
        index: int,
        entry: str | None,
        entry_value: float,
        bound_name: str,
        bound: float,
    ) -> None:
        self.index = index
        self.entry = entry
        self.entry_value = entry_value
        self.bound_name = bound_name
        self.bound = bound
        super().__init__(name, value, requirement)


class UnsupportedChainError(RLEDControlError, ValueError):
    """The URDF chain cannot be handled (mimic joint, closed chain, unreachable tip, ...)."""


class UnreachableTargetError(RLEDControlError, ValueError):
    """The task-space target lies outside the arm's reach."""


class StationaryTipError(RLEDControlError, ValueError):
    """The tip does not move along the task axes anywhere the arm can go: J(q) = 0.

    A tip on every joint's axis (a frame at a revolute joint's origin, or on its axis)
    cannot be driven by any controller, and the default gain rules divide by σ_max(J).

    Attributes:
        tip: the tip frame.
        task_axes: the task axes.
        configurations: how many configurations were examined.
        sigma_max: the largest σ_max(J) among them. [m/rad or m/m]
        where: which configurations, e.g. ``"a seeded workspace sample"``.
    """

    def __init__(
        self, tip: str, task_axes: str, configurations: int, sigma_max: float, where: str
    ) -> None:
        self.tip = tip
        self.task_axes = task_axes
        self.configurations = configurations
        self.sigma_max = sigma_max
        self.where = where
        super().__init__(
            f"the tip '{tip}' does not move along the task axes '{task_axes}' in any of the "
            f"{configurations} configurations of {where} (largest σ_max(J) = "
            f"{sigma_max:.3g}): it lies on the joints' axes, or moves only off the task "
            "axes; choose another tip (see `rled-control frames`) or other task axes"
        )


class ConfigError(RLEDControlError, ValueError):
    """A scenario configuration is invalid; ``path`` names the offending key.

    Attributes:
        path: the offending key's path, e.g. ``controller.gains.K_v[1]``.
        message: what is wrong and what is valid (without the path and the source).
        source: the config file, or ``None``.
    """

    def __init__(self, path: str, message: str, source: str | None = None) -> None:
        self.path = path
        self.message = message
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__(f"{prefix}{path}: {message}")


class SimulationDivergedError(RLEDControlError, RuntimeError):
    """The closed loop diverged or produced a non-finite value.

    Attributes:
        time: simulated time [s] at which the divergence was detected.
        state: the full closed-loop state at that time.
        result: the trajectory computed up to that time (a ``SimulationResult``).
    """

    def __init__(self, time: float, state: Any, reason: str, result: Any = None) -> None:
        self.time = time
        self.state = state
        self.reason = reason
        self.result = result
        super().__init__(f"simulation diverged at t = {time:.6g} s: {reason}; state = {state!r}")


class SimulationStalledError(SimulationDivergedError):
    """The ODE solver stalled: far more work than a run of that length costs.

    Far more right-hand-side evaluations (or wall time) than usual: the run stops with its
    record instead of crawling for minutes.

    A :class:`SimulationDivergedError` (so code that keeps a diverged run's partial record
    keeps this one's too); ``reason`` says which budget ran out.
    """

    def __init__(self, time: float, state: Any, reason: str, result: Any = None) -> None:
        super().__init__(time, state, reason, result)
        self.args = (f"simulation stalled at t = {time:.6g} s: {reason}",)


class StartCollisionWarning(RLEDControlWarning, UserWarning):
    """A run starts with two non-adjacent links in collision; it is simulated as asked.

    Issued by :func:`rled_control.design.from_arm.scenario_from_arm` when the start the user gave is
    in self-collision, or when no configuration of the default start's sample is collision-free (the
    URDF's collision geometry overlaps almost everywhere; pass such pairs as ``ignored_pairs`` to
    :class:`~rled_control.arm.collision.SelfCollisionChecker`, as MoveIt's SRDFs list them under
    ``disable_collisions``).

    Attributes:
        given: whether the start was the user's (``q0``) or the default rule's.
        q0: the start [rad or m].
        pairs: the colliding link pairs with the fraction of the sample each collides in
            (1.0 for a given start's own pairs).
        sample_size: configurations examined (1 for a given start).
    """

    def __init__(
        self,
        given: bool,
        q0: Sequence[float],
        pairs: Sequence[tuple[tuple[str, str], float]],
        sample_size: int,
    ) -> None:
        self.given = given
        self.q0 = tuple(float(v) for v in q0)
        self.pairs = tuple((tuple(pair), float(fraction)) for pair, fraction in pairs)
        self.sample_size = sample_size
        listed = ", ".join(
            f"{a}-{b}" + ("" if given else f" ({fraction:.0%})") for (a, b), fraction in self.pairs
        )
        if given:
            text = f"the given start q0 is in self-collision: {listed}"
        else:
            text = (
                f"no collision-free default start among {sample_size} configurations; the "
                f"pairs that collide most often in them: {listed}; starting in collision"
            )
        super().__init__(text)


class InertiaWarning(RLEDControlWarning, UserWarning):
    """A link's ``<inertial>`` tensor is not that of a rigid body; the URDF is used as written.

    Issued once per offending link when an arm is loaded (see :mod:`rled_control.arm.inertia`).

    Attributes:
        source: the URDF file.
        link: the link's name.
        mass: its ``<mass>`` [kg].
        inertia: ``(ixx, ixy, ixz, iyy, iyz, izz)`` as written [kg·m²].
        principal_moments: the tensor's eigenvalues, ascending [kg·m²].
        problems: what is wrong, one sentence each.
    """

    def __init__(
        self,
        source: str,
        link: str,
        mass: float,
        inertia: Sequence[float],
        principal_moments: Sequence[float],
        problems: Sequence[str],
    ) -> None:
        self.source = source
        self.link = link
        self.mass = mass
        self.inertia = tuple(inertia)
        self.principal_moments = tuple(principal_moments)
        self.problems = tuple(problems)
        written = ", ".join(
            f"{name}={value:.6g}"
            for name, value in zip(
                ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), self.inertia, strict=True
            )
        )
        super().__init__(
            f"URDF '{source}': link '{link}' (mass {mass:.6g} kg, inertia {written} kg·m²): "
            + "; ".join(self.problems)
            + ". The dynamics use it as written."
        )


class SimulationInterruptedError(RLEDControlError, KeyboardInterrupt):
    """The run was interrupted (Ctrl-C; the command line turns SIGTERM into the same).

    A ``KeyboardInterrupt``, so code that lets Ctrl-C through still stops; catch this class
    to keep the partial record. Its ``__cause__`` is the interrupt that stopped the run.

    Attributes:
        time: simulated time [s] the run had reached: the solver's last accepted step
            (continuous mode) or the last recorded sample (sampled mode, and continuous
            mode when the interrupt came while it recorded its samples after solving).
        state: the full closed-loop state at that time.
        result: the trajectory recorded up to that time (a ``SimulationResult`` with
            ``truncated=True`` and ``divergence = Divergence(time, "interrupted ...")``, so
            ``result.interrupted`` is true); its last sample is the last output time at or
            before ``time``.
    """

    def __init__(self, time: float, state: Any, result: Any = None) -> None:
        self.time = time
        self.state = state
        self.result = result
        super().__init__(f"simulation interrupted at t = {time:.6g} s")


def _bytes(count: float) -> str:
    """A byte count in kB, MB, GB or TB (powers of 1000), 3 significant digits."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if count >= scale:
            return f"{count / scale:.3g} {unit}"
    return f"{count:.0f} B"


class CompiledBackendUnavailableError(RLEDControlError, RuntimeError):
    """The compiled closed loop was required (``backend: compiled``) but cannot run here.

    Attributes:
        reason: why (no C++ compiler, a failed build, a feature the kernel does not
            implement, ...); with ``backend: auto`` the run takes the Python path instead
            and its record says the same reason.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(f"the compiled closed loop is unavailable: {reason}")


class RecordTooLargeError(RLEDControlError, MemoryError):
    """The run's record would not fit in the memory available; raised before allocating.

    Attributes:
        samples: output samples the record would hold.
        values_per_sample: values recorded per sample.
        record_bytes: the record's size [bytes].
        peak_bytes: the estimated peak memory of the run [bytes].
        available_bytes: the memory available [bytes].
        available_source: what bounds the available memory.
        horizon: the requested horizon [s].
        output_rate: the requested output rate [Hz].
        max_output_rate: the largest output rate that fits at this horizon [Hz].
        max_horizon: the largest horizon that fits at this output rate [s].
    """

    def __init__(
        self,
        *,
        samples: int,
        values_per_sample: int,
        record_bytes: int,
        peak_bytes: int,
        available_bytes: int,
        available_source: str,
        horizon: float,
        output_rate: float,
        max_output_rate: float,
        max_horizon: float,
    ) -> None:
        self.samples = samples
        self.values_per_sample = values_per_sample
        self.record_bytes = record_bytes
        self.peak_bytes = peak_bytes
        self.available_bytes = available_bytes
        self.available_source = available_source
        self.horizon = horizon
        self.output_rate = output_rate
        self.max_output_rate = max_output_rate
        self.max_horizon = max_horizon
        super().__init__(
            f"the record of this run would not fit in memory: {samples:,} output samples "
            f"(horizon {horizon:g} s at output_rate {output_rate:g} Hz) of "
            f"{values_per_sample} values, {_bytes(record_bytes)}, and about "
            f"{_bytes(peak_bytes)} at the peak while simulating, against "
            f"{_bytes(available_bytes)} available ({available_source}); lower "
            f"simulation.output_rate to at most {max_output_rate:.3g} Hz, or the horizon "
            f"to at most {max_horizon:.3g} s"
        )


class UntrustedCacheError(RLEDControlError, PermissionError):
    """A cache folder or entry that another user could have written; it is not used.

    Code in the cache (a compiled kernel, the regressor's generated source) runs in this
    process, so a cache is trusted only as ssh trusts its keys: owned by the current user and
    not writable by group or others (:mod:`rled_control.support.cache_trust`).

    Attributes:
        path: the folder or file.
        owner: its owner's user id.
        mode: its permission bits (``0o777`` masked).
        user: the current (effective) user id.
        problem: what is wrong, e.g. ``"owned by uid 65534 (nobody)"``.
    """

    def __init__(self, path: str, owner: int, mode: int, user: int, problem: str) -> None:
        self.path = path
        self.owner = owner
        self.mode = mode
        self.user = user
        self.problem = problem
        super().__init__(
            f"the cache {path} is {problem} (mode {mode:#o}); a cache is used only when it "
            f"is owned by you (uid {user}) and not writable by group or others: remove it, "
            "or set RLED_CONTROL_CACHE to a folder of your own"
        )


class CacheWarning(RLEDControlWarning, UserWarning):
    """A cache was not used (untrusted, unreadable or read-only without the entry).

    The run goes on: the compiled kernel falls back to the Python path, the regressor is
    generated again without the cache. The message names the path and what to do.
    """
