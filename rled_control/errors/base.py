"""The roots of rled-control's exceptions and warnings, and the helpers their messages share."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "RLEDControlError",
    "RLEDControlWarning",
]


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
