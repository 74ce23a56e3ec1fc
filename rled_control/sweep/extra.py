"""The sweep extra: the packages a sweep needs beyond the base install, checked first.

``pip install 'rled-control[sweep]'`` installs Dask distributed (the cluster), pandas and
pyarrow (the table). :func:`check_sweep_extra` imports each and raises
:class:`SweepExtraMissingError` naming the missing ones and the install command, so that a
sweep without them stops before its first run rather than after its last (where the table
is written).
"""

from __future__ import annotations

import importlib

from rled_control.errors import RLEDControlError

#: The install command of the extra.
INSTALL_COMMAND = "pip install 'rled-control[sweep]'"
#: The modules of the extra: Dask distributed (the cluster), pandas and pyarrow (the table).
MODULES = ("distributed", "pandas", "pyarrow")


class SweepExtraMissingError(RLEDControlError, ImportError):
    """A package of the sweep extra cannot be imported.

    Attributes:
        missing: module → why it cannot be imported (the ``ImportError``'s message).
    """

    def __init__(self, missing: dict[str, str]) -> None:
        self.missing = missing
        listing = "; ".join(f"{module} ({reason})" for module, reason in missing.items())
        super().__init__(
            f"a sweep needs the sweep extra, which is not installed: {listing}. Install it "
            f"with: {INSTALL_COMMAND}"
        )


def check_sweep_extra() -> None:
    """Import the modules of :data:`MODULES`.

    Raises:
        SweepExtraMissingError: one or more of them cannot be imported (names them all).
    """
    missing = {}
    for module in MODULES:
        try:
            importlib.import_module(module)
        except ImportError as error:
            missing[module] = str(error)
    if missing:
        raise SweepExtraMissingError(missing)
