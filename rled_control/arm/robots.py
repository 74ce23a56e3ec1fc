"""The robots of the ``example-robot-data`` package: their URDF files by loader name."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType

from rled_control.errors import RLEDControlError, _MessageKeyError

#: example-robot-data loader overrides for upstream registry mistakes
#: (``ROBOTS["ur3"]`` is the UR5 loader in example-robot-data-loaders 5.0.0).
_LOADER_OVERRIDES: Mapping[str, str] = MappingProxyType({"ur3": "UR3Loader"})


class UnknownRobotError(RLEDControlError, _MessageKeyError):
    """An example-robot-data name that has no URDF loader; lists the valid names."""

    def __init__(self, name: str, available: Sequence[str]) -> None:
        self.name = name
        self.available = tuple(available)
        super().__init__(
            f"example-robot-data has no URDF robot named '{name}'. "
            f"Available names: {list(self.available)}"
        )


def example_robot_data_urdf(name: str) -> tuple[Path, Path]:
    """URDF path and ``package://`` root of an ``example-robot-data`` robot.

    Raises:
        UnknownRobotError: no URDF loader of that name.
    """
    from example_robot_data import robots_loader

    urdf_loaders = {
        key: loader for key, loader in robots_loader.ROBOTS.items() if loader.urdf_filename
    }
    if name not in urdf_loaders:
        raise UnknownRobotError(name, sorted(urdf_loaders))
    loader = urdf_loaders[name]
    if name in _LOADER_OVERRIDES:
        loader = getattr(robots_loader, _LOADER_OVERRIDES[name])
    subpath = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    model_dir = Path(robots_loader.getModelPath(subpath))
    return (model_dir / subpath).resolve(), (model_dir / ".." / "..").resolve()
