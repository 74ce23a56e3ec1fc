"""Whether a cache folder or entry may be used: owned by this user, writable only by them.

The caches (``$RLED_CONTROL_CACHE``, else ``~/.cache/rled-control``) hold code that this
process loads and runs: the compiled closed-loop kernel (:mod:`rled_control.compiled.build`)
and the kinematic regressor's generated Python and C (:mod:`rled_control.kinematics.codegen`).
A cache another user can write is a way to run their code as this user (as root, for a
shared ``$RLED_CONTROL_CACHE``). So, as ssh does for its keys (``StrictModes``), a cache
folder and each entry read from it must be owned by the effective user and not writable by
group or others; :func:`check_trusted` raises
:class:`~rled_control.errors.UntrustedCacheError` otherwise, naming the path, its owner and
mode, and what to do.

Checking the entry folder and the entry suffices: whoever controls the folder's parent can
only put a folder of their own in its place (refused), and nobody but its owner can change
what a trusted folder holds. The ownership is that of the path as resolved (symbolic links
followed).

What a refusal means is the caller's: the kernel falls back to the Python path (its
documented fallback), the regressor is generated again without the cache; both say so with
a :class:`~rled_control.errors.CacheWarning`.
"""

from __future__ import annotations

import os
import pwd
import stat
from pathlib import Path

from rled_control.errors import UntrustedCacheError

__all__ = ["check_trusted", "private_mode"]


def _user_name(uid: int) -> str:
    try:
        return pwd.getpwuid(uid).pw_name
    except KeyError:
        return "unknown user"


def check_trusted(path: Path) -> None:
    """Raise if ``path`` (a folder or file, which must exist) is not this user's alone.

    Raises:
        UntrustedCacheError: owned by another user, or writable by group or others.
        OSError: it cannot be examined (missing, unreadable parent).
    """
    info = os.stat(path)
    user = os.geteuid()
    mode = stat.S_IMODE(info.st_mode)
    problems = []
    if info.st_uid != user:
        problems.append(f"owned by uid {info.st_uid} ({_user_name(info.st_uid)}), not by you")
    writable = [
        who for who, bit in (("group", stat.S_IWGRP), ("others", stat.S_IWOTH)) if mode & bit
    ]
    if writable:
        problems.append(f"writable by {' and '.join(writable)}")
    if problems:
        raise UntrustedCacheError(str(path), info.st_uid, mode, user, " and ".join(problems))


def private_mode(path: Path) -> None:
    """Remove group and others' write permission from ``path`` (a file or folder just made).

    Under a umask such as 002, new cache files would otherwise be group-writable and
    refused by :func:`check_trusted` on the next read.
    """
    mode = stat.S_IMODE(os.stat(path).st_mode)
    if mode & (stat.S_IWGRP | stat.S_IWOTH):
        os.chmod(path, mode & ~(stat.S_IWGRP | stat.S_IWOTH))
