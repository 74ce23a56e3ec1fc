"""What a run keeps: the output-time grid and the preallocated record the two modes fill.

:func:`output_times` is the grid of recorded samples (every 1/rate, and the horizon itself);
a :class:`Recorder` holds the arrays of one run, filled in blocks by the continuous mode
(:mod:`rled_control.simulation.continuous`), the sampled mode
(:mod:`rled_control.simulation.sampled`) or their compiled counterparts
(:mod:`rled_control.compiled.drive`), and becomes the run's
:class:`~rled_control.results.result.SimulationResult`, complete or cut short.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from tqdm import tqdm

from rled_control.measurement import Measurement
from rled_control.plant.camera import CameraFrames
from rled_control.results.record import RunRecord
from rled_control.results.result import Divergence, SimulationResult

__all__ = ["PROGRESS_DELAY", "progress_bar", "Recorder", "output_times"]

#: wall time [s] after which an automatic progress bar appears
PROGRESS_DELAY = 2.0


def progress_bar(progress: bool | None, samples: int, elapsed: float) -> Any:
    """The recording's progress bar over ``samples``, shown as the integration's is.

    With ``progress`` None it appears once the run (``elapsed`` [s] of it before the
    recording) has taken :data:`PROGRESS_DELAY` s of wall time: at once after a long
    integration.
    """
    return tqdm(
        total=samples,
        unit=" samples",
        desc="recording",
        delay=max(PROGRESS_DELAY - elapsed, 0.0) if progress is None else 0.0,
        disable=progress is False,
        leave=False,
    )


class Recorder:
    """Preallocated output arrays, filled in blocks of output samples."""

    def __init__(self, count: int, n: int, m: int, blocks: dict[str, int]) -> None:
        self.count = 0
        self.t = np.empty(count)
        self.q = np.empty((count, n))
        self.qd = np.empty((count, n))
        self.I = np.empty((count, n))  # noqa: E741
        self.I_d = np.empty((count, n))
        self.u = np.empty((count, n))
        self.X = np.empty((count, m))
        self.blocks = {name: np.empty((count, size)) for name, size in blocks.items()}
        self.controller_state: np.ndarray | None = None  # at the last recorded sample
        self.camera_frames: CameraFrames | None = None

    def add_many(
        self,
        t: np.ndarray,
        measurements: Measurement,
        desired_current: np.ndarray,
        voltage: np.ndarray,
        estimates: Any,
    ) -> None:
        """Append len(t) samples: true measurements, controller I_d, applied u, estimates."""
        i = self.count
        k = i + t.size
        self.t[i:k] = t
        self.q[i:k] = measurements.q
        self.qd[i:k] = measurements.qd
        self.I[i:k] = measurements.I
        self.X[i:k] = measurements.X
        self.I_d[i:k] = desired_current
        self.u[i:k] = voltage
        for name, array in self.blocks.items():
            array[i:k] = getattr(estimates, name)
        self.count = k

    def result(
        self,
        record: RunRecord,
        metadata: dict[str, Any],
        wall_time: float,
        divergence: Divergence | None,
    ) -> SimulationResult:
        """The samples recorded so far as a result (``truncated`` when ``divergence`` is set)."""
        k = self.count
        series = {name: getattr(self, name)[:k] for name in ("t", "q", "qd", "I", "I_d", "u")}
        return SimulationResult(
            X=self.X[:k],
            e=self.X[:k] - np.array(record.target),
            estimates={name: block[:k] for name, block in self.blocks.items()},
            record=record,
            metadata=metadata,
            truncated=divergence is not None,
            wall_time=wall_time,
            divergence=divergence,
            final_controller_state=self.controller_state,
            camera_frames=self.camera_frames,
            **series,
        )


def output_times(horizon: float, rate: float) -> np.ndarray:
    """The recorded sample times [s]: k / rate up to the horizon, and the horizon itself."""
    count = int(math.floor(horizon * rate + 1e-9))
    times = np.arange(count + 1) / rate
    if horizon - times[-1] > 1e-12 * max(1.0, horizon):
        times = np.append(times, horizon)
    return times
