"""The cache's trust: an untrusted cache refused, a cache not used (compiled kernels, code)."""

from __future__ import annotations

from rled_control.errors.base import (
    RLEDControlError,
    RLEDControlWarning,
)

__all__ = [
    "CacheWarning",
    "UntrustedCacheError",
]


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
