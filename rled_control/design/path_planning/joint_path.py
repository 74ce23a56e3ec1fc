r"""The geometric joint path q0 → goal: a straight line where it is free, else OMPL's RRT-Connect.

**The rule** (:func:`joint_path`): the goal candidates are tried in their order
(:mod:`.goal`); the first whose straight line from q0 is valid at the resolution of
:mod:`.validity` gives a ``"straight"`` path (a straight move is preferred to a planned one).
When none is, RRT-Connect (OMPL, ``ompl.geometric.RRTConnect``) searches the path box
(:mod:`.limits`; ±π around q0 and the goals for joints without limits) for a path from q0 to
any of the first :data:`PLANNED_GOALS` candidates (``ompl.base.GoalStates``, which its goal
tree grows from), with the validity checker of :mod:`.validity` and OMPL's discrete motion
check at the same resolution, within the budget. The path found is simplified
(``PathSimplifier.reduceVertices``, ``partialShortcutPath``, then ``reduceVertices`` again:
vertex removals and shortcuts, each kept only if its new segment is valid; no B-spline
smoothing, which would add vertices) and is ``"planned"``; its last vertex is the goal.

**Reproducibility.** OMPL's random numbers come from a process-wide seed generator:
``ompl.util.RNG.setSeed(seed + 1)`` is called right before the planner, its sampler and the
simplifier are made (so their generators are the same for the same seed), and RRT-Connect
stops at its first solution, so the same seed gives the same path whatever the budget left.
OMPL's log is silenced to errors for the call (its seed notice would otherwise print).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from rled_control.design.path_planning.goal import GoalCandidate
from rled_control.design.path_planning.validity import RESOLUTION, Validity

__all__ = ["PLANNED_GOALS", "JointPath", "joint_path"]

#: Goal candidates a planned path may end at (the best first).
PLANNED_GOALS = 4


@dataclass(frozen=True)
class JointPath:
    """A geometric joint path.

    Attributes:
        waypoints: the path's vertices (k, n), q0 first, the goal last [rad or m].
        kind: ``"straight"`` or ``"planned"``.
        goal: the candidate it ends at.
        solved: whether a path was found (``False``: the planner ran out of budget).
        seconds: the OMPL search's wall time (0 for a straight path) [s].
    """

    waypoints: np.ndarray
    kind: str
    goal: GoalCandidate | None
    solved: bool
    seconds: float


def joint_path(
    q0: np.ndarray,
    candidates: list[GoalCandidate],
    validity: Validity,
    budget: float,
    seed: int,
    straight_only: bool = False,
) -> JointPath:
    """The joint path of the module's rule (``solved=False`` when none is found).

    Args:
        q0: the start (n,).
        candidates: the goal candidates, best first (at least one).
        validity: the validity of configurations and motions.
        budget: the RRT-Connect search's wall-time budget [s].
        seed: the seed of OMPL's random numbers.
        straight_only: try only the straight lines (no collision geometry: a straight line in
            the convex box is always valid, so the search is never needed).
    """
    for candidate in candidates:
        if validity.segment_free(q0, candidate.q):
            return JointPath(np.vstack([q0, candidate.q]), "straight", candidate, True, 0.0)
    if straight_only:
        return JointPath(np.vstack([q0, candidates[0].q]), "straight", None, False, 0.0)
    return _rrt_connect(q0, candidates[:PLANNED_GOALS], validity, budget, seed)


def _rrt_connect(
    q0: np.ndarray,
    candidates: list[GoalCandidate],
    validity: Validity,
    budget: float,
    seed: int,
) -> JointPath:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    n = q0.size
    ends = np.vstack([q0] + [c.q for c in candidates])
    box = validity.box
    lower = np.where(np.isfinite(box.path_lower), box.path_lower, ends.min(axis=0) - np.pi)
    upper = np.where(np.isfinite(box.path_upper), box.path_upper, ends.max(axis=0) + np.pi)
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) + 1)  # 0 is refused by OMPL
        space = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        for j in range(n):
            bounds.setLow(j, float(lower[j]))
            bounds.setHigh(j, float(upper[j]))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)

        def is_valid(state: object) -> bool:
            q = np.array([state[j] for j in range(n)])  # type: ignore[index]
            return bool(validity.valid(q))

        setup.setStateValidityChecker(is_valid)
        information = setup.getSpaceInformation()
        # OMPL checks motions at this fraction of the space's extent (Euclidean): a step of
        # RESOLUTION in the L2 norm, so at most RESOLUTION in every joint
        information.setStateValidityCheckingResolution(RESOLUTION / space.getMaximumExtent())
        start = space.allocState()
        for j in range(n):
            start[j] = float(q0[j])
        setup.setStartState(start)
        goals = ob.GoalStates(information)
        for candidate in candidates:
            state = space.allocState()
            for j in range(n):
                state[j] = float(candidate.q[j])
            goals.addState(state)
        setup.setGoal(goals)
        setup.setPlanner(og.RRTConnect(information))
        setup.setup()
        began = time.perf_counter()
        status = setup.solve(float(budget))
        seconds = time.perf_counter() - began
        if not (setup.haveExactSolutionPath() and str(status) == "Exact solution"):
            return JointPath(np.vstack([q0, candidates[0].q]), "planned", None, False, seconds)
        path = setup.getSolutionPath()
        simplifier = og.PathSimplifier(information)
        simplifier.reduceVertices(path)
        simplifier.partialShortcutPath(path)
        simplifier.reduceVertices(path)
        waypoints = np.array(
            [[path.getState(i)[j] for j in range(n)] for i in range(path.getStateCount())]
        )
    finally:
        ou.setLogLevel(level)
    waypoints[0] = q0
    reached = int(np.argmin([np.max(np.abs(waypoints[-1] - c.q)) for c in candidates]))
    waypoints[-1] = candidates[reached].q
    return JointPath(waypoints, "planned", candidates[reached], True, seconds)
