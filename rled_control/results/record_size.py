r"""The memory a run's record needs, estimated before any of it is allocated.

A run records :math:`N` output samples: one every :math:`1/f_o` seconds from 0 to the
horizon :math:`T`, the horizon itself included (:math:`N = \lfloor T f_o \rfloor + 1`, plus
one when :math:`T` is not on the grid; the recorder keeps one spare row). Each sample holds

.. math::

    r = 1 + 5\,n + m + e

values of 8 bytes: the time; :math:`q, \dot q, I, I_d, u` (n each); :math:`X` (m); the
estimates the controller describes (:attr:`~rled_control.controllers.base.Controller.estimate_info`,
e entries in all), :math:`e = l + 5n` for SP-ID (:math:`\hat\theta_J`, l, and the five
actuator diagonals :math:`\hat\theta_K, \hat L, \hat R, \hat K_E, \hat K'_N`, n each). The closed
loop's state has :math:`s` entries (3n for the plant plus the controller's). The record itself
is :math:`8 N r` bytes, but the peak while simulating is larger: beside the recorder, the
continuous mode keeps the raw states (:math:`s` per sample) until it has solved, then measures
them and evaluates the controller in batches of
:data:`~rled_control.simulation.run.RECORD_BATCH` samples; the sampled mode keeps the raw states
and the controller outputs (:math:`s + m + 2n`); then the result copies the record.

The rule, in either mode: :math:`8 \cdot 2 (r + s)` bytes per output sample, plus
:data:`FIXED_BYTES` (64 MiB) for what does not grow with the record (the batches, the imports
of the figures' and the save's modules, compression buffers). Measured
(``benchmarks/bench_record_memory.py``: peak resident memory of a run and its ``result.npz``
write at 5·10⁴ and 1.5·10⁵ samples, the growth per sample and the intercept), the rule
exceeds the growth by 1.91-2.50× (continuous) and 1.69-2.54× (sampled) on the paper's arm,
UR5 and Panda, which set it, and by 1.83-2.34× and 1.67-2.66× on generated chains of 2 to 14
joints (one prismatic, one with a single task axis), which did not; the intercepts were at
most 36 MB, and the rule's total was 1.83-2.56× the measured peak. Under ``ulimit -v`` 4 GB,
the paper's case at the largest horizon the rule allowed (4590 s at 1 kHz, estimate 3.67 GB)
ran to the end with a peak of 2.26 GB (``--no-figures``; measured before the record became a
:class:`~rled_control.results.record.RunRecord`, whose per-sample size is the same).

The figures of ``rled-control run`` are **not** in the estimate: Matplotlib draws every
sample, and on the paper's arm at 4·10⁵ samples they raised the peak from 345 MB to 659 MB
(about 1 kB per sample above the rule's 784 B); use ``--no-figures`` for records near the
limit.

:func:`check_record_size` refuses a run whose estimated peak exceeds the memory this process
may still take (:func:`available_memory`: the least of the system's available memory, the
cgroup limit less its usage, and the address-space limit less this process's size), with a
:class:`~rled_control.errors.RecordTooLargeError` that gives the sizes and the largest
``output_rate`` and horizon that fit. Nothing is allocated before the check.
"""

from __future__ import annotations

import math
import os
import resource
from pathlib import Path
from typing import NamedTuple

from rled_control.errors import RecordTooLargeError

__all__ = [
    "AvailableMemory",
    "RecordSize",
    "available_memory",
    "check_record_size",
    "estimate_record_size",
    "output_sample_count",
]

#: bytes of one recorded value (float64)
VALUE_BYTES = 8
#: peak copies of each record and state value
PEAK_COPIES = 2
#: memory of a run that does not grow with its record (imports of the figures' and the save's
#: modules, compression buffers) [bytes]
FIXED_BYTES = 64 * 2**20


class RecordSize(NamedTuple):
    """The size of a run's record.

    Attributes:
        samples: output samples N (rows of the recorder).
        values_per_sample: recorded values per sample, r = 1 + 5 n + m + e.
        state_size: entries of the closed-loop state, s.
        mode: ``"continuous"`` or ``"sampled"``.
    """

    samples: int
    values_per_sample: int
    state_size: int
    mode: str

    @property
    def record_bytes(self) -> int:
        """The record's arrays: 8 N r [bytes]."""
        return VALUE_BYTES * self.samples * self.values_per_sample

    @property
    def peak_bytes_per_sample(self) -> int:
        """Estimated peak memory per output sample while simulating and saving [bytes]."""
        return VALUE_BYTES * PEAK_COPIES * (self.values_per_sample + self.state_size)

    @property
    def peak_bytes(self) -> int:
        """Estimated peak memory of the whole run [bytes]: per sample, plus FIXED_BYTES."""
        return self.samples * self.peak_bytes_per_sample + FIXED_BYTES


class AvailableMemory(NamedTuple):
    """How much more memory this process may take, and what bounds it.

    Attributes:
        bytes: the amount [bytes].
        source: what sets it, e.g. ``"MemAvailable in /proc/meminfo"``.
    """

    bytes: int
    source: str


def output_sample_count(horizon: float, rate: float) -> int:
    """The number of output times of a run, without building them.

    Equal to ``len(rled_control.simulation.run._output_times(horizon, rate))``: the grid
    ``k / rate`` up to the horizon, plus the horizon when it is not on the grid.
    """
    count = int(math.floor(horizon * rate + 1e-9))
    last = count / rate
    return count + 1 + (1 if horizon - last > 1e-12 * max(1.0, horizon) else 0)


def estimate_record_size(
    *,
    horizon: float,
    output_rate: float,
    joints: int,
    task_axes: int,
    estimate_values: int,
    state_size: int,
    mode: str,
) -> RecordSize:
    """The record size of a run (see the module docstring).

    Args:
        horizon: simulated duration [s].
        output_rate: the rate of the recorded samples (in sampled mode the rounded one) [Hz].
        joints: n.
        task_axes: m.
        estimate_values: e, the estimates' entries (l + 5 n for SP-ID).
        state_size: s, the closed-loop state's entries.
        mode: ``"continuous"`` or ``"sampled"``.
    """
    samples = output_sample_count(horizon, output_rate) + 1  # the recorder's spare row
    return RecordSize(samples, 1 + 5 * joints + task_axes + estimate_values, state_size, mode)


def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _status_kilobytes(field: str) -> int | None:
    try:
        lines = Path("/proc/self/status").read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        if line.startswith(field + ":"):
            return int(line.split()[1]) * 1024
    return None


def _cgroup_headroom() -> int | None:
    """The cgroup memory limit less its usage (cgroup v2 or v1), or None without a limit."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        _, controllers, group = line.split(":", 2)
        relative = group.lstrip("/")
        if controllers == "":  # cgroup v2
            folder = Path("/sys/fs/cgroup") / relative
            limit, usage = folder / "memory.max", folder / "memory.current"
        elif "memory" in controllers.split(","):  # cgroup v1
            folder = Path("/sys/fs/cgroup/memory") / relative
            if not folder.is_dir():  # the container's own root
                folder = Path("/sys/fs/cgroup/memory")
            limit, usage = folder / "memory.limit_in_bytes", folder / "memory.usage_in_bytes"
        else:
            continue
        limit_bytes, usage_bytes = _read_int(limit), _read_int(usage)
        if limit_bytes is not None and usage_bytes is not None and limit_bytes < 2**60:
            return max(0, limit_bytes - usage_bytes)
    return None


def available_memory() -> AvailableMemory | None:
    """The memory this process may still take: the least of what the system reports.

    Candidates: ``MemAvailable`` of ``/proc/meminfo`` (else the free physical pages of
    ``os.sysconf``), the cgroup memory limit less the cgroup's usage, and the address-space
    limit (``ulimit -v``) less this process's virtual size. None when none is known.
    """
    candidates: list[AvailableMemory] = []
    meminfo = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                meminfo = int(line.split()[1]) * 1024
    except OSError:
        pass
    if meminfo is not None:
        candidates.append(AvailableMemory(meminfo, "MemAvailable in /proc/meminfo"))
    else:
        try:
            pages = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
            candidates.append(AvailableMemory(int(pages), "free physical memory"))
        except (ValueError, OSError, AttributeError):
            pass
    headroom = _cgroup_headroom()
    if headroom is not None:
        candidates.append(AvailableMemory(headroom, "the cgroup memory limit less its usage"))
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        size = _status_kilobytes("VmSize") or 0
        candidates.append(
            AvailableMemory(
                max(0, soft - size), "the address-space limit (ulimit -v) less this process"
            )
        )
    return min(candidates, key=lambda candidate: candidate.bytes) if candidates else None


def _floor_3(value: float) -> float:
    """``value`` rounded down to 3 significant digits (so that the suggestion fits)."""
    if value <= 0.0:
        return 0.0
    scale = 10.0 ** (math.floor(math.log10(value)) - 2)
    return math.floor(value / scale) * scale


def check_record_size(
    size: RecordSize,
    *,
    horizon: float,
    output_rate: float,
    available: AvailableMemory | None,
) -> None:
    """Refuse a run whose estimated peak memory exceeds what is available.

    Args:
        size: the run's record size (:func:`estimate_record_size`).
        horizon: the run's horizon [s] (for the suggestion).
        output_rate: its output rate [Hz] (for the suggestion).
        available: the memory available (:func:`available_memory`); None: no check.

    Raises:
        RecordTooLargeError: the estimate exceeds ``available.bytes``; the message gives
            the sizes and the largest output rate and horizon that fit.
    """
    if available is None or size.peak_bytes <= available.bytes:
        return
    fitting_samples = max(available.bytes - FIXED_BYTES, 0) / size.peak_bytes_per_sample
    raise RecordTooLargeError(
        samples=size.samples,
        values_per_sample=size.values_per_sample,
        record_bytes=size.record_bytes,
        peak_bytes=size.peak_bytes,
        available_bytes=available.bytes,
        available_source=available.source,
        horizon=horizon,
        output_rate=output_rate,
        max_output_rate=_floor_3(max(fitting_samples - 2.0, 0.0) / horizon),
        max_horizon=_floor_3(max(fitting_samples - 2.0, 0.0) / output_rate),
    )
