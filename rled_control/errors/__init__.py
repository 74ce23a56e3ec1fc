"""Exceptions of rled-control.

Every exception derives from :class:`RLEDControlError` and from the built-in exception a caller
would naturally catch (``KeyError`` for an unknown name, ``ValueError`` for a bad value,
``FileNotFoundError`` for a missing file), as python-control does. Each carries the data that
explains it as attributes, and its message names what was wrong and what is valid.

They live by domain and are all importable from here (``from rled_control.errors import X``):
:mod:`~rled_control.errors.base` (the roots), :mod:`~rled_control.errors.arm` (the URDF, frames,
joints, task axes, chain, reach, inertias, a start in collision),
:mod:`~rled_control.errors.meshes` (mesh files), :mod:`~rled_control.errors.config` (parameters,
bounds, sample counts, scenario keys), :mod:`~rled_control.errors.simulation` (a run's early
stops, its record's size, the compiled loop), :mod:`~rled_control.errors.planning` (a path
planning refusal) and :mod:`~rled_control.errors.cache` (the cache's
trust). This package is the bottom layer: it imports nothing else of rled-control.
"""

from rled_control.errors.arm import (
    InertiaWarning,
    InvalidTaskAxesError,
    StartCollisionWarning,
    StationaryTipError,
    UnknownFrameError,
    UnknownJointError,
    UnreachableTargetError,
    UnsupportedChainError,
    UrdfDoctypeError,
    UrdfNotFoundError,
    UrdfParseError,
)
from rled_control.errors.base import RLEDControlError, RLEDControlWarning
from rled_control.errors.base import _listing as _listing  # private helpers, kept importable
from rled_control.errors.base import _MessageKeyError as _MessageKeyError
from rled_control.errors.cache import (
    CacheWarning,
    UntrustedCacheError,
)
from rled_control.errors.config import (
    ConfigError,
    InvalidParameterError,
    OutsideBoundsError,
    SampleCountError,
)
from rled_control.errors.meshes import (
    MeshFileError,
    MeshNotFoundError,
)
from rled_control.errors.planning import (
    PathPlanningError,
    StartInCollisionError,
)
from rled_control.errors.simulation import (
    CompiledBackendUnavailableError,
    RecordTooLargeError,
    SimulationDivergedError,
    SimulationInterruptedError,
    SimulationStalledError,
)
from rled_control.errors.simulation import _bytes as _bytes

__all__ = [
    "CacheWarning",
    "CompiledBackendUnavailableError",
    "ConfigError",
    "InertiaWarning",
    "InvalidParameterError",
    "InvalidTaskAxesError",
    "MeshFileError",
    "MeshNotFoundError",
    "OutsideBoundsError",
    "PathPlanningError",
    "RLEDControlError",
    "RLEDControlWarning",
    "RecordTooLargeError",
    "SampleCountError",
    "SimulationDivergedError",
    "SimulationInterruptedError",
    "SimulationStalledError",
    "StartCollisionWarning",
    "StartInCollisionError",
    "StationaryTipError",
    "UnknownFrameError",
    "UnknownJointError",
    "UnreachableTargetError",
    "UnsupportedChainError",
    "UntrustedCacheError",
    "UrdfDoctypeError",
    "UrdfNotFoundError",
    "UrdfParseError",
]
