r"""Self-collision of an arm from its URDF's ``<collision>`` geometry (Pinocchio and coal).

Which pairs are checked. Pinocchio folds every fixed joint, and every joint the
:class:`~rled_control.arm.model.ArmModel` locks, into the body it hangs from, so a *body* is a
joint of the reduced model (0 = the base and everything fixed to it) and each URDF link's
geometry belongs to one body. A pair of geometries is checked unless

* both are on the **same body**: links fixed to each other (by fixed or locked joints, or two
  ``<collision>`` elements of one link) never move relative to each other, so their contact,
  if any, is permanent and says nothing about a motion; or
* their bodies are **adjacent**: one is the parent of the other in the reduced model, i.e. a
  single moving joint connects them. Links connected by a joint touch at that joint by
  construction; this is the ``reason="Adjacent"`` rule of MoveIt's SRDF, applied after the
  fixed joints are folded (a flange link fixed to link 3 is adjacent to link 4 as link 3 is).

Every other pair (two bodies two or more moving joints apart, the base included) is checked.
A reported pair is named by the URDF links the two geometries belong to, in the order of the
URDF's ``<collision>`` elements. Some URDFs model geometry that overlaps *at every
configuration* between bodies two joints apart (baxter's ``*_visual`` sleeve links); pass
such pairs as ``ignored_pairs`` (MoveIt's SRDFs list them as ``disable_collisions``), or let
:func:`always_colliding_pairs` find them: pairs in collision at :data:`ALWAYS_FRACTION` or
more of a seeded sample of configurations inside the limits, the rule of MoveIt's setup
assistant ("Always in collision"). The run checks of :mod:`rled_control.results.diagnosis` and the
default start leave those out (``ignore_always_colliding=True``) and say so.

The threshold, 90 % of :data:`ALWAYS_SAMPLE` = 200 samples, is below the fraction it is meant
to catch, so that a 200-sample estimate does not miss it: Baxter's forearm sleeve
(``right_upper_forearm_visual``, fixed to the lower elbow) overlaps ``right_lower_forearm`` in
184 of the 200 (92 %), and a 95 % threshold left it checked and Baxter without one free start
candidate. A pair that really overlaps in 93 % of the joint space is found with probability
≈ 0.95 (binomial, mean 186, s.d. 3.6), one that overlaps in 80 % or less is taken for an
overlap with probability < 10⁻³ (mean 160, s.d. 5.7). On the 14 example-robot-data arms with
collision geometry the pairs fall into two groups: 92-100 % (Baxter's two sleeves, Panda's
link1/link3, Talos's link5/link7) and at most 68.5 % (Baxter's shoulder/elbow), nothing between.

The first collision of a record. :meth:`SelfCollisionChecker.first_collision` checks the
record on a grid of at most :data:`GRID_RATE` samples per second, then scans at full
resolution the samples between the last collision-free grid sample and the first colliding
one, so the time it returns is the record's own first colliding sample for every collision
that lasts until the next grid sample (10 ms at 100 Hz). A contact shorter than a grid step
that starts and ends between two grid samples can be missed; pass ``grid_rate=None`` to check
every sample.

The expensive part, loading the meshes, is done once per arm
(:meth:`~rled_control.arm.model.ArmModel.collision_model` keeps it); a checker copies that
geometry, chooses its pairs and holds its own Pinocchio work buffers, so one checker must not
be used from several threads at once.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from rled_control.arm.derived import DerivedCache, content_key, mesh_stamps
from rled_control.arm.model import ArmModel
from rled_control.errors import (
    MeshFileError,
    MeshNotFoundError,
    RLEDControlError,
    UnknownFrameError,
)

#: Grid of :meth:`SelfCollisionChecker.first_collision` [samples per second]: a check costs
#: 20-200 µs (UR5, Panda), so 100 Hz keeps a 10 s record under 0.2 s.
GRID_RATE = 100.0

#: A pair of URDF link names.
LinkPair = tuple[str, str]
#: Configurations sampled by :func:`always_colliding_pairs`.
ALWAYS_SAMPLE = 200
#: A pair in collision at this fraction of that sample or more is always in collision [-]
#: (below the 92 % of Baxter's forearm sleeve with room for the sample's spread: module
#: docstring).
ALWAYS_FRACTION = 0.9
#: The always-colliding pairs of each arm content (and collision mesh files) found in this
#: process (:mod:`rled_control.arm.derived`).
ALWAYS_COLLIDING: DerivedCache[tuple[tuple[str, str], ...]] = DerivedCache()


class CollisionCheckUnavailableError(RLEDControlError, RuntimeError):
    """Self-collision cannot be checked: no collision geometry, or its meshes are missing.

    Attributes:
        reason: why, in words.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(f"self-collision cannot be checked: {reason}")


@dataclass(frozen=True)
class SelfCollision:
    """The first self-collision of a record.

    Attributes:
        time: the time of the first colliding sample [s].
        index: its index in the record.
        pairs: every pair of links in collision then (at least one).
        q: the joint positions then [rad or m], shape (n,).
    """

    time: float
    index: int
    pairs: tuple[LinkPair, ...]
    q: tuple[float, ...]

    @property
    def pair(self) -> LinkPair:
        """The first of :attr:`pairs`."""
        return self.pairs[0]


class SelfCollisionChecker:
    """Checks an arm's non-adjacent link pairs for collision (rule in the module docstring).

    Args:
        arm: the arm; its collision geometry is loaded once and kept by the arm.
        ignored_pairs: pairs of URDF link names not to check, in either order.
        ignore_always_colliding: also leave out the pairs of :func:`always_colliding_pairs`.
        security_margin: a checked pair closer than this counts as in collision (coal's
            ``CollisionRequest.security_margin``; 0: contact) [m]. With a margin every check
            tests every pair (no broad phase, whose boxes are not inflated by it).
        margin_exempt: pairs checked without the margin (for contact only), in either order.

    Attributes:
        arm: the arm.
        available: whether collisions can be checked at all; when not, :attr:`reason` says
            why and every check raises :class:`CollisionCheckUnavailableError`.
        reason: why the check is unavailable, or ``None``.
        pairs: the link pairs that are checked, in URDF order (empty when unavailable).

    Raises:
        UnknownFrameError: an ignored pair names a link that is not in the URDF.
        ValueError: an ignored pair that does not name two links.
    """

    def __init__(
        self,
        arm: ArmModel,
        ignored_pairs: Iterable[Sequence[str]] = (),
        *,
        ignore_always_colliding: bool = False,
        security_margin: float = 0.0,
        margin_exempt: Iterable[Sequence[str]] = (),
    ) -> None:
        if not (np.isfinite(security_margin) and security_margin >= 0.0):
            raise ValueError(
                f"security_margin must be a finite distance >= 0 m, got {security_margin!r}"
            )
        self.security_margin = float(security_margin)
        exempt = {frozenset(pair) for pair in margin_exempt}
        self.arm = arm
        ignored = [tuple(pair) for pair in ignored_pairs]
        if ignore_always_colliding:
            ignored.extend(always_colliding_pairs(arm))
        for pair in ignored:
            if len(pair) != 2:
                raise ValueError(f"an ignored pair names two links, got {pair!r}")
            for link in pair:
                if link not in arm.urdf.links:
                    raise UnknownFrameError(link, arm.urdf.links, what="ignored collision link")
        ignored_sets = {frozenset(pair) for pair in ignored}
        self.reason: str | None = None
        self.pairs: tuple[LinkPair, ...] = ()
        self._pair_links: list[LinkPair] = []
        geometry = self._load(arm)
        if geometry is None:
            self.available = False
            return
        self.available = True
        model = arm.pinocchio_model
        objects = list(geometry.geometryObjects)
        links = [model.frames[item.parentFrame].name for item in objects]
        bodies = [int(item.parentJoint) for item in objects]
        for first in range(len(objects)):
            for second in range(first + 1, len(objects)):
                body_a, body_b = bodies[first], bodies[second]
                same = body_a == body_b
                adjacent = model.parents[body_a] == body_b or model.parents[body_b] == body_a
                if same or adjacent or frozenset((links[first], links[second])) in ignored_sets:
                    continue
                geometry.addCollisionPair(pin.CollisionPair(first, second))
                self._pair_links.append((links[first], links[second]))
        self.pairs = tuple(dict.fromkeys(self._pair_links))
        self._geometry = geometry
        self._geometry_data = pin.GeometryData(geometry)
        self._data = model.createData()
        # Broad phase (a dynamic AABB tree) for the yes/no check: it tests only the pairs
        # whose bounding boxes overlap (Panda: 3x faster than every pair, UR5: as fast).
        for k, pair in enumerate(self._pair_links):
            if frozenset(pair) not in exempt:
                self._geometry_data.collisionRequests[k].security_margin = self.security_margin
        self._broad_phase = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            model, geometry, self._geometry_data
        )

    def _load(self, arm: ArmModel) -> Any:
        """A copy of the arm's collision geometry, or ``None`` with :attr:`reason` set."""
        if not arm.urdf.links_with_collision:
            self.reason = f"the URDF '{arm.urdf_path}' has no <collision> geometry"
            return None
        try:
            return arm.collision_model().copy()
        except (MeshNotFoundError, MeshFileError) as error:
            self.reason = str(error)
            return None

    def __repr__(self) -> str:
        state = f"{len(self.pairs)} pairs" if self.available else f"unavailable: {self.reason}"
        return f"SelfCollisionChecker('{self.arm.urdf.robot_name}', {state})"

    # ------------------------------------------------------------------ checks
    def _require(self) -> None:
        if not self.available:
            raise CollisionCheckUnavailableError(str(self.reason))

    def _collides(self, q: np.ndarray) -> bool:
        """Whether any checked pair collides at q (broad phase, stops at the first that does)."""
        if self.security_margin > 0.0:
            return bool(
                pin.computeCollisions(
                    self.arm.pinocchio_model,
                    self._data,
                    self._geometry,
                    self._geometry_data,
                    self.arm.to_pinocchio(q),
                    True,
                )
            )
        return bool(
            pin.computeCollisions(
                self.arm.pinocchio_model,
                self._data,
                self._broad_phase,
                self.arm.to_pinocchio(q),
                True,
            )
        )

    def collides(self, q: Sequence[float] | np.ndarray) -> bool:
        """Whether any checked pair collides at q (n,): the fast yes/no check (broad phase).

        Raises:
            CollisionCheckUnavailableError: see :attr:`available`.
        """
        self._require()
        return self._collides(np.asarray(q, dtype=float))

    def in_collision(self, q: Sequence[float] | np.ndarray) -> tuple[LinkPair, ...]:
        """The link pairs in collision at the joint positions q (n,) [rad or m]; ``()`` if none.

        Raises:
            CollisionCheckUnavailableError: see :attr:`available`.
        """
        self._require()
        pin.computeCollisions(
            self.arm.pinocchio_model,
            self._data,
            self._geometry,
            self._geometry_data,
            self.arm.to_pinocchio(np.asarray(q, dtype=float)),
            False,
        )
        results = self._geometry_data.collisionResults
        hits = [
            link_pair for k, link_pair in enumerate(self._pair_links) if results[k].isCollision()
        ]
        return tuple(dict.fromkeys(hits))

    def collision_free(self, configurations: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
        """Whether each configuration of a sample (k, n) is free of self-collision, shape (k,).

        Raises:
            CollisionCheckUnavailableError: see :attr:`available`.
            ValueError: the sample is not of shape (k, n).
        """
        self._require()
        sample = np.asarray(configurations, dtype=float)
        if sample.ndim != 2 or sample.shape[1] != self.arm.n:
            raise ValueError(
                f"configurations must have shape (k, {self.arm.n}), got {sample.shape}"
            )
        return np.array([not self._collides(q) for q in sample], dtype=bool)

    def first_collision(
        self,
        t: Sequence[float] | np.ndarray,
        q: Sequence[Sequence[float]] | np.ndarray,
        grid_rate: float | None = GRID_RATE,
    ) -> SelfCollision | None:
        """The first self-collision of a record, or ``None`` if it has none.

        Args:
            t: sample times, non-decreasing [s], shape (N,).
            q: joint positions at those times [rad or m], shape (N, n).
            grid_rate: samples per second of the coarse pass (see the module docstring);
                ``None`` checks every sample.

        Raises:
            CollisionCheckUnavailableError: see :attr:`available`.
            ValueError: shapes that do not match, decreasing times, or a grid rate <= 0.
        """
        self._require()
        times = np.asarray(t, dtype=float)
        positions = np.asarray(q, dtype=float)
        if times.ndim != 1 or positions.shape != (times.size, self.arm.n):
            raise ValueError(
                f"t must have shape (N,) and q shape (N, {self.arm.n}); got {times.shape} "
                f"and {positions.shape}"
            )
        if times.size == 0:
            return None
        if np.any(np.diff(times) < 0.0):
            raise ValueError("the record's times must be non-decreasing")
        grid = _grid_indices(times, grid_rate)
        previous = -1  # last grid index found free; the refinement starts after it
        for index in grid:
            if not self._collides(positions[index]):
                previous = index
                continue
            first = next(k for k in range(previous + 1, index + 1) if self._collides(positions[k]))
            return SelfCollision(
                time=float(times[first]),
                index=first,
                pairs=self.in_collision(positions[first]),
                q=tuple(float(value) for value in positions[first]),
            )
        return None


def _grid_indices(times: np.ndarray, grid_rate: float | None) -> np.ndarray:
    """Indices of the first sample at or after each grid time, the first and last included."""
    if grid_rate is None:
        return np.arange(times.size)
    if not grid_rate > 0.0:
        raise ValueError(f"grid_rate must be > 0 samples per second or None, got {grid_rate!r}")
    count = int(np.floor((times[-1] - times[0]) * grid_rate)) + 1
    grid_times = times[0] + np.arange(count) / grid_rate
    indices = np.searchsorted(times, grid_times, side="left")
    return np.unique(np.concatenate([indices[indices < times.size], [times.size - 1]]))


def always_colliding_pairs(arm: ArmModel) -> tuple[LinkPair, ...]:
    """Pairs in collision at :data:`ALWAYS_FRACTION` or more of a seeded sample (kept by the arm).

    The sample: :data:`ALWAYS_SAMPLE` configurations uniform inside the joint limits (±π where
    a joint has none), seed 0. Such a pair's geometry overlaps by construction of the URDF, not
    because of a motion. ``()`` when the URDF has no usable collision geometry.
    """
    cached = getattr(arm, "_always_colliding_pairs", None)
    if cached is not None:
        return tuple(cached)
    # an arm of the same content and mesh files: the pairs found in this process before
    key = (content_key(arm), mesh_stamps(arm, "collision"), ALWAYS_SAMPLE, ALWAYS_FRACTION)
    pairs = ALWAYS_COLLIDING.get(key, lambda: _sample_always_colliding(arm))
    arm._always_colliding_pairs = pairs  # type: ignore[attr-defined]  # kept by the arm
    return pairs


def _sample_always_colliding(arm: ArmModel) -> tuple[LinkPair, ...]:
    """:func:`always_colliding_pairs` computed on its seeded sample."""
    checker = SelfCollisionChecker(arm)
    pairs: tuple[LinkPair, ...] = ()
    if checker.available:
        lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
        upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
        sample = np.random.default_rng(0).uniform(lower, upper, size=(ALWAYS_SAMPLE, arm.n))
        counts: dict[LinkPair, int] = {}
        for q in sample:
            for pair in checker.in_collision(q):
                counts[pair] = counts.get(pair, 0) + 1
        pairs = tuple(
            pair for pair, count in counts.items() if count >= ALWAYS_FRACTION * ALWAYS_SAMPLE
        )
    return pairs


def first_collision(
    arm: ArmModel,
    t: Sequence[float] | np.ndarray,
    q: Sequence[Sequence[float]] | np.ndarray,
    grid_rate: float | None = GRID_RATE,
    *,
    ignore_always_colliding: bool = False,
) -> SelfCollision | None:
    """The first self-collision of a record of ``arm`` (see ``SelfCollisionChecker``).

    Raises:
        CollisionCheckUnavailableError: the arm's URDF has no usable collision geometry.
    """
    return SelfCollisionChecker(
        arm, ignore_always_colliding=ignore_always_colliding
    ).first_collision(t, q, grid_rate)


def collision_free(
    arm: ArmModel,
    configurations: Sequence[Sequence[float]] | np.ndarray,
    *,
    ignore_always_colliding: bool = False,
) -> np.ndarray:
    """Whether each configuration (k, n) of ``arm`` is free of self-collision, shape (k,).

    Raises:
        CollisionCheckUnavailableError: the arm's URDF has no usable collision geometry.
    """
    checker = SelfCollisionChecker(arm, ignore_always_colliding=ignore_always_colliding)
    return checker.collision_free(configurations)
