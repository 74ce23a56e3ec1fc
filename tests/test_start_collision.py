"""A run that starts in self-collision is announced (StartCollisionWarning), given or default."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from rled_control.arm.collision import SelfCollisionChecker
from rled_control.design.from_arm import scenario_from_arm, start_candidates
from rled_control.errors import StartCollisionWarning, StartInCollisionError

from .arms import load_arm


def _colliding_and_free(checker: SelfCollisionChecker, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A colliding and a collision-free configuration from a seeded sample, by the checker."""
    sample = np.random.default_rng(7).uniform(-np.pi, np.pi, size=(400, n))
    colliding = np.array([bool(checker.in_collision(q)) for q in sample])
    return sample[colliding][0], sample[~colliding][0]


def test_a_given_start_in_collision_warns_with_its_pairs() -> None:
    """Without a path the warning names exactly the pairs at q0; a free q0 gives none.

    With the path (the default) such a start is refused with the same pairs
    (StartInCollisionError), unless allowed: then it is warned about and planned from.
    """
    arm = load_arm("ur5")
    checker = SelfCollisionChecker(arm, ignore_always_colliding=True)
    colliding, free = _colliding_and_free(checker, arm.n)
    target = arm.position(free)
    with pytest.warns(StartCollisionWarning) as caught:
        scenario_from_arm(arm, target, q0=colliding, path=False)
    (warning,) = [w.message for w in caught if isinstance(w.message, StartCollisionWarning)]
    assert warning.given
    assert {pair for pair, _ in warning.pairs} == set(checker.in_collision(colliding))
    np.testing.assert_allclose(warning.q0, colliding)
    with warnings.catch_warnings():
        warnings.simplefilter("error", StartCollisionWarning)
        scenario_from_arm(arm, arm.position(colliding), q0=free, path=False)
    with pytest.raises(StartInCollisionError) as refused:
        scenario_from_arm(arm, target, q0=colliding)
    assert set(refused.value.pairs) == set(checker.in_collision(colliding))
    with pytest.warns(StartCollisionWarning):
        allowed = scenario_from_arm(arm, target, q0=colliding, allow_start_collision=True)
    assert allowed.controller.reference_path is not None


def test_a_default_start_warns_only_when_no_sampled_configuration_is_free() -> None:
    """Baxter's sleeve geometry leaves no free configuration: warned, and the start collides.

    UR5 has free configurations: its default start is one, without a warning.
    """
    baxter = load_arm("baxter")
    with pytest.warns(StartCollisionWarning) as caught:
        start = start_candidates(baxter)[0]
    (warning,) = [w.message for w in caught if isinstance(w.message, StartCollisionWarning)]
    assert not warning.given and warning.sample_size > 1
    checker = SelfCollisionChecker(baxter, ignore_always_colliding=True)
    assert checker.in_collision(start)
    fractions = [fraction for _, fraction in warning.pairs]
    assert fractions == sorted(fractions, reverse=True) and 0 < fractions[-1] <= 1
    ur5 = load_arm("ur5")
    with warnings.catch_warnings():
        warnings.simplefilter("error", StartCollisionWarning)
        ur5_start = start_candidates(ur5)[0]
    assert not SelfCollisionChecker(ur5, ignore_always_colliding=True).in_collision(ur5_start)
