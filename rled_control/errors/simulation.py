"""Errors of a run: divergence, stall, interrupt, a record too large, no compiled loop."""

from __future__ import annotations

from typing import Any

from rled_control.errors.base import RLEDControlError

__all__ = [
    "CompiledBackendUnavailableError",
    "RecordTooLargeError",
    "SimulationDivergedError",
    "SimulationInterruptedError",
    "SimulationStalledError",
]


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
