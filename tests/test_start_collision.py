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


# A slider (prismatic j2 along x, range ±1 m) on a turntable (j1 about z) over a base cylinder
# of radius 0.5 m about z. The slider's two links (one body, two <collision> geometries, each
# checked against the base's) carry cubes of half-size 0.05 m at x = -0.5 and x = +0.5 of
# their frames: the first is over the base cylinder for j2 in
# (-1.05, 0.05), the second for j2 in (-0.05, 1.05). Each pair collides in about half of the
# configurations (neither is "always colliding"), and one of them at every configuration.
NO_FREE_URDF = """<robot name='two_cubes'>
  <link name='base'><collision><geometry><cylinder radius='0.5' length='0.1'/></geometry>
  </collision></link>
  <link name='link1'/>
  <link name='link2'><collision><origin xyz='-0.5 0 0'/><geometry><box size='0.1 0.1 0.1'/>
  </geometry></collision></link>
  <link name='link3'><collision><origin xyz='0.5 0 0'/><geometry><box size='0.1 0.1 0.1'/>
  </geometry></collision></link>
  <link name='tip'/>
  <joint name='j1' type='revolute'><parent link='base'/><child link='link1'/>
    <origin xyz='0 0 0.3'/>
    <axis xyz='0 0 1'/><limit lower='-3.2' upper='3.2' effort='1' velocity='1'/></joint>
  <joint name='j2' type='prismatic'><parent link='link1'/><child link='link2'/>
    <origin xyz='0 0 -0.3'/>
    <axis xyz='1 0 0'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>
  <joint name='fixed3' type='fixed'><parent link='link2'/><child link='link3'/></joint>
  <joint name='fixed_tip' type='fixed'><parent link='link3'/><child link='tip'/></joint>
</robot>
"""


def test_a_default_start_warns_only_when_no_sampled_configuration_is_free(tmp_path) -> None:
    """No free configuration: warned, and the start collides; UR5 and Baxter: a free start.

    The two-cube slider (NO_FREE_URDF) collides at every configuration with one pair or the
    other, neither always. UR5 has free configurations, and so has Baxter once its forearm
    sleeve overlap (in 92 % of the sample) counts as always colliding: their default starts
    are free, without a warning.
    """
    from rled_control import ArmModel
    from rled_control.arm.collision import always_colliding_pairs

    path = tmp_path / "two_cubes.urdf"
    path.write_text(NO_FREE_URDF)
    blocked = ArmModel.from_urdf(path, tip="tip", task_axes="xy")
    assert always_colliding_pairs(blocked) == ()
    with pytest.warns(StartCollisionWarning) as caught:
        start = start_candidates(blocked)[0]
    (warning,) = [w.message for w in caught if isinstance(w.message, StartCollisionWarning)]
    assert not warning.given and warning.sample_size > 1
    checker = SelfCollisionChecker(blocked, ignore_always_colliding=True)
    assert checker.in_collision(start)
    fractions = [fraction for _, fraction in warning.pairs]
    assert fractions == sorted(fractions, reverse=True) and 0 < fractions[-1] <= 1
    for name in ("ur5", "baxter"):
        arm = load_arm(name)
        with warnings.catch_warnings():
            warnings.simplefilter("error", StartCollisionWarning)
            free_start = start_candidates(arm)[0]
        assert not SelfCollisionChecker(arm, ignore_always_colliding=True).in_collision(free_start)
