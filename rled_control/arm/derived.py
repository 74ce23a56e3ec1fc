"""Values derived from an arm's content, kept once per process across arm objects.

A sweep resolves a fresh :class:`~rled_control.arm.model.ArmModel` from the same URDF for every
run, and each fresh arm used to redo the work that depends only on the URDF: the reduced
collision geometry (loading the meshes), the pairs whose geometry always overlaps (a 200-
configuration sample), the default start's candidates (a 256-configuration collision sample
and the σ_min(J) of each) and the inverse kinematics that checks a target's reach. Those
values are kept here under the arm's :func:`content_key`, so that an arm built from the same
text is served them at once.

What keeps the values true: the key is a digest of everything the arm is built from (the
URDF's exact text, its path, the tip, the task axes, the gravity, the locked joints and the
package folders); values that read mesh files also record each mesh file's size and
modification time (:func:`mesh_stamps`) and are recomputed when one differs. A changed URDF
is a different key; a changed mesh fails its stamp. Values are returned as copies where they
are mutable (arrays), and a cache holds at most :data:`CACHE_SIZE` arms.
"""

from __future__ import annotations

import hashlib
import os
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import TYPE_CHECKING, Generic, TypeVar

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel

__all__ = ["CACHE_SIZE", "DerivedCache", "content_key", "mesh_stamps"]

#: Most entries one :class:`DerivedCache` keeps (least recently used dropped first).
CACHE_SIZE = 32

Value = TypeVar("Value")

#: One mesh file's identity on disk: its path, size [bytes] and modification time [ns]
#: (``None`` for both when the file is missing).
MeshStamp = tuple[str, int | None, int | None]


def content_key(arm: ArmModel) -> str:
    """A digest of what ``arm`` is built from: two arms with equal keys are the same arm.

    The URDF's text and path, the tip, the task axes, the gravity, the locked joints and the
    package folders (SHA-256). Computed once per arm object and kept by it.
    """
    cached = getattr(arm, "_content_key", None)
    if isinstance(cached, str):
        return cached
    digest = hashlib.sha256()
    parts = (
        arm.urdf_text,
        str(arm.urdf_path),
        arm.tip,
        arm.task_axes,
        repr(tuple(float(g) for g in arm.gravity)),
        repr(sorted((str(k), float(v)) for k, v in arm.locked_joints.items())),
        repr(tuple(str(d) for d in arm.package_dirs)),
    )
    for part in parts:
        digest.update(part.encode("utf-8"))
        digest.update(b"\x00")
    key = digest.hexdigest()
    arm._content_key = key  # type: ignore[attr-defined]  # kept by the arm
    return key


def mesh_stamps(arm: ArmModel, kind: str) -> tuple[MeshStamp, ...]:
    """Size and modification time of each ``kind`` (``"collision"``/``"visual"``) mesh file."""
    from rled_control.arm.geometry import resolve_mesh_uri

    stamps: list[MeshStamp] = []
    for mesh in arm.urdf.meshes:
        if mesh.kind != kind:
            continue
        path = resolve_mesh_uri(mesh.filename, arm.urdf_path.parent, arm.package_dirs)
        if path is None:
            stamps.append((mesh.filename, None, None))
            continue
        status = os.stat(path)
        stamps.append((str(path), int(status.st_size), int(status.st_mtime_ns)))
    return tuple(stamps)


class DerivedCache(Generic[Value]):
    """A bounded least-recently-used map from a key to a value computed on the first miss.

    Args:
        size: most entries kept.
    """

    def __init__(self, size: int = CACHE_SIZE) -> None:
        self._size = size
        self._entries: OrderedDict[Hashable, Value] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def lookup(self, key: Hashable) -> Value | None:
        """The value under ``key`` (counted as a hit), or ``None`` (counted as a miss)."""
        with self._lock:
            if key in self._entries:
                self._entries.move_to_end(key)
                self.hits += 1
                return self._entries[key]
            self.misses += 1
            return None

    def store(self, key: Hashable, value: Value) -> None:
        """Keep ``value`` under ``key`` (dropping the least recently used beyond the size)."""
        with self._lock:
            self._entries[key] = value
            self._entries.move_to_end(key)
            while len(self._entries) > self._size:
                self._entries.popitem(last=False)

    def get(self, key: Hashable, compute: Callable[[], Value]) -> Value:
        """The value under ``key``, computed by ``compute()`` (and kept) when absent.

        An exception of ``compute`` passes through and nothing is kept.
        """
        found = self.lookup(key)
        if found is not None:
            return found
        value = compute()
        self.store(key, value)
        return value

    def clear(self) -> None:
        """Drop every entry (and the counts)."""
        with self._lock:
            self._entries.clear()
            self.hits = self.misses = 0
