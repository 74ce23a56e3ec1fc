"""Self-collision: the pairs checked, hand-computed contacts, the first collision of a record."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from example_robot_data import robots_loader

from rled_control import ArmModel
from rled_control.arm.collision import (
    CollisionCheckUnavailableError,
    SelfCollision,
    SelfCollisionChecker,
    collision_free,
    first_collision,
)
from rled_control.arm.model import example_robot_data_urdf
from rled_control.errors import UnknownFrameError

from .arms import load_arm

# A turntable (revolute j1 about z) carrying a slider (prismatic j2 along x). Base: a cube of
# half-size BASE_HALF centred at (BASE_X, 0, 0). link1: a cylinder of radius 0.55 about z at
# the origin, overlapping the base cube (adjacent: never reported). link2: a cube of half-size
# SLIDER_HALF centred at (SLIDER_X, 0, 0) in its frame; link3, fixed to link2 (same body), a
# cube of half-size SMALL_HALF at the same centre, inside link2's cube (never reported).
BASE_X, BASE_HALF = 0.6, 0.1
SLIDER_X, SLIDER_HALF, SMALL_HALF = 0.2, 0.05, 0.02


def box(half: float, x: float) -> str:
    """A <collision> cube of half-size ``half`` centred at (x, 0, 0)."""
    size = f"{2 * half} {2 * half} {2 * half}"
    return (
        f"<collision><origin xyz='{x} 0 0'/><geometry><box size='{size}'/></geometry></collision>"
    )


TURNTABLE_URDF = f"""<robot name='turntable'>
  <link name='base'>{box(BASE_HALF, BASE_X)}</link>
  <link name='link1'><collision><geometry><cylinder radius='0.55' length='0.1'/></geometry>
  </collision></link>
  <link name='link2'>{box(SLIDER_HALF, SLIDER_X)}</link>
  <link name='link3'>{box(SMALL_HALF, SLIDER_X)}</link>
  <link name='tip'/>
  <joint name='j1' type='revolute'><parent link='base'/><child link='link1'/>
    <axis xyz='0 0 1'/><limit lower='-3.2' upper='3.2' effort='1' velocity='1'/></joint>
  <joint name='j2' type='prismatic'><parent link='link1'/><child link='link2'/>
    <axis xyz='1 0 0'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>
  <joint name='fixed3' type='fixed'><parent link='link2'/><child link='link3'/></joint>
  <joint name='fixed_tip' type='fixed'><parent link='link3'/><child link='tip'/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def turntable(tmp_path_factory: pytest.TempPathFactory) -> ArmModel:
    """The hand-written turntable-and-slider arm."""
    path = tmp_path_factory.mktemp("turntable") / "turntable.urdf"
    path.write_text(TURNTABLE_URDF)
    return ArmModel.from_urdf(path, tip="tip", task_axes="xy")


def slider_contact(q: tuple[float, float], half: float) -> bool:
    """Hand evaluation: does a cube of half-size ``half`` on the slider touch the base cube?

    At j1 = 0 the two cubes are axis-aligned and both centred on the x axis, so they overlap
    iff their centres are closer along x than the sum of their half-sizes. At j1 = ±π/2 the
    slider's cube lies on the y axis, at least 0.6 m from the base cube's centre line.
    """
    angle, slide = q
    if angle == 0.0:
        return abs(slide + SLIDER_X - BASE_X) < BASE_HALF + half
    if abs(abs(angle) - np.pi / 2) < 1e-12:
        return False
    raise ValueError("only j1 = 0 or ±π/2 are evaluated by hand")


def test_pairs_skip_the_same_body_and_adjacent_bodies(turntable: ArmModel) -> None:
    """Only the base against the slider's two links is checked.

    link1 is adjacent to the base and to the slider's body; link3 is fixed to link2 (one body).
    """
    checker = SelfCollisionChecker(turntable)
    assert checker.available and checker.reason is None
    assert checker.pairs == (("base", "link2"), ("base", "link3"))


@pytest.mark.parametrize(
    "q",
    [
        (0.0, 0.26),  # link2 overlaps the base cube by 1 cm, link3 does not reach it
        (0.0, 0.24),  # a 1 cm gap
        (0.0, 0.30),  # both overlap
        (0.0, 0.54),  # link2 overlaps from the far side
        (0.0, -0.5),  # far away on the near side
        (np.pi / 2, 0.4),  # would overlap at j1 = 0; the turntable swings it away
        (-np.pi / 2, 0.4),
    ],
)
def test_contacts_match_the_hand_evaluation(turntable: ArmModel, q: tuple[float, float]) -> None:
    """in_collision reports (base, link2) and (base, link3) exactly where the cubes overlap.

    The cylinder of link1 overlaps the base cube and link2's cube at every q: adjacent, never
    reported.
    """
    expected = tuple(
        pair
        for pair, half in ((("base", "link2"), SLIDER_HALF), (("base", "link3"), SMALL_HALF))
        if slider_contact(q, half)
    )
    checker = SelfCollisionChecker(turntable)
    assert checker.in_collision(q) == expected
    assert collision_free(turntable, [q]).tolist() == [not expected]


def test_ignored_pairs_are_not_checked(turntable: ArmModel) -> None:
    """An ignored pair (either order) is dropped; an unknown link is an error listing links."""
    checker = SelfCollisionChecker(turntable, ignored_pairs=[("link2", "base")])
    assert checker.pairs == (("base", "link3"),)
    assert checker.in_collision((0.0, 0.3)) == (("base", "link3"),)
    with pytest.raises(UnknownFrameError, match="'nowhere' does not exist.*'link2'"):
        SelfCollisionChecker(turntable, ignored_pairs=[("nowhere", "base")])


def test_no_collision_geometry_is_unavailable() -> None:
    """The paper's URDF has no <collision>: the checker says so, and every check raises."""
    checker = SelfCollisionChecker(load_arm("paper"))
    assert not checker.available and checker.pairs == ()
    assert "has no <collision> geometry" in str(checker.reason)
    with pytest.raises(CollisionCheckUnavailableError, match="no <collision> geometry"):
        checker.in_collision(np.zeros(2))
    with pytest.raises(CollisionCheckUnavailableError):
        first_collision(load_arm("paper"), [0.0], [[0.0, 0.0]])
    assert "no <collision>" in repr(checker)


def test_missing_collision_meshes_are_unavailable(tmp_path: Path) -> None:
    """UR5 with package_dirs that do not hold its meshes: unavailable, naming the mesh."""
    urdf_path, _ = example_robot_data_urdf("ur5")
    arm = ArmModel.from_urdf(urdf_path, tip="tool0", package_dirs=[tmp_path])
    checker = SelfCollisionChecker(arm)
    assert not checker.available
    assert "meshes/ur5/collision" in str(checker.reason) and str(tmp_path) in str(checker.reason)
    with pytest.raises(CollisionCheckUnavailableError):
        collision_free(arm, np.zeros((1, arm.n)))


def srdf_configuration(name: str, state: str, arm: ArmModel) -> np.ndarray:
    """The joint vector of an example-robot-data SRDF group state, read by Pinocchio."""
    loader = robots_loader.ROBOTS[name]
    urdf_path, _ = example_robot_data_urdf(name)
    srdf = urdf_path.parent.parent / loader.srdf_subpath / loader.srdf_filename
    full = pin.buildModelFromUrdf(str(urdf_path))
    pin.loadReferenceConfigurations(full, str(srdf), False)
    reference = full.referenceConfigurations[state]
    return np.array([reference[full.joints[full.getJointId(j)].idx_q] for j in arm.joint_names])


def test_ur5_and_panda_rest_configurations() -> None:
    """UR5 at q = 0 and Panda at its SRDF 'default' state are free of self-collision.

    Panda at q = 0, outside joint 4's range [-3.07, -0.07], folds link 5 onto link 7 and the
    hand (two and three joints apart): pairs beyond adjacency are checked.
    """
    ur5, panda = load_arm("ur5"), load_arm("panda")
    assert SelfCollisionChecker(ur5).in_collision(np.zeros(ur5.n)) == ()
    default = srdf_configuration("panda", "default", panda)
    assert np.all((panda.lower_limits <= default) & (default <= panda.upper_limits))
    checker = SelfCollisionChecker(panda)
    assert checker.in_collision(default) == ()
    assert not panda.lower_limits[3] <= 0.0 <= panda.upper_limits[3]
    assert checker.in_collision(np.zeros(panda.n)) == (
        ("panda_link5", "panda_link7"),
        ("panda_link5", "panda_hand"),
    )


def scan_every_sample(checker: SelfCollisionChecker, t: np.ndarray, q: np.ndarray) -> int | None:
    """Reference: the index of the first sample in collision, checking every one of them."""
    return next((k for k in range(t.size) if checker.in_collision(q[k])), None)


@pytest.mark.parametrize("seed", range(4))
def test_grid_and_refine_finds_the_first_colliding_sample(seed: int) -> None:
    """first_collision on the 100 Hz grid + refinement agrees with a scan of every sample.

    Records: UR5 moving at constant joint speed, 1 kHz (odd seeds: random steps of 0.5-1.5
    ms), from a collision-free configuration to a colliding one, both drawn with the seed.
    """
    arm = load_arm("ur5")
    checker = SelfCollisionChecker(arm)
    rng = np.random.default_rng(seed)
    sample = rng.uniform(-np.pi, np.pi, size=(200, arm.n))
    free = checker.collision_free(sample)
    start, end = sample[free][0], sample[~free][0]
    steps = rng.uniform(0.5e-3, 1.5e-3, 1999) if seed % 2 else np.full(1999, 1e-3)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    q = start + (t / t[-1])[:, None] * (end - start)
    found = checker.first_collision(t, q)
    reference = scan_every_sample(checker, t, q)
    assert reference is not None and reference > 0
    assert isinstance(found, SelfCollision)
    assert found.index == reference and found.time == t[reference]
    assert found.pairs == checker.in_collision(q[reference]) and found.pair == found.pairs[0]
    np.testing.assert_array_equal(found.q, q[reference])
    assert checker.first_collision(t, q, grid_rate=None) == found


def test_collision_free_record_and_bad_records(turntable: ArmModel) -> None:
    """A record that never collides gives None; mismatched shapes and a bad grid are errors."""
    t = np.linspace(0.0, 1.0, 101)
    q = np.column_stack([np.zeros(101), np.linspace(-0.5, 0.2, 101)])
    assert first_collision(turntable, t, q) is None
    hit = first_collision(turntable, t, np.column_stack([np.zeros(101), np.linspace(0, 0.4, 101)]))
    assert hit is not None and hit.pairs == (("base", "link2"),)
    assert hit.q[1] > 0.25 and abs(hit.q[1] - 0.25) <= 0.004 + 1e-12  # the first sample past it
    with pytest.raises(ValueError, match=r"q shape \(N, 2\)"):
        first_collision(turntable, t, q[:, :1])
    with pytest.raises(ValueError, match="non-decreasing"):
        first_collision(turntable, t[::-1], q)
    with pytest.raises(ValueError, match="grid_rate must be > 0"):
        first_collision(turntable, t, q, grid_rate=0.0)


@pytest.mark.parametrize("case", ["ur5", "panda", "z1", "kinova"])
def test_broad_phase_check_agrees_with_every_pair(case: str) -> None:
    """collision_free (broad phase, first hit) is in_collision (every pair) == () on a sample.

    300 seeded configurations inside the joint limits (±π where none), both outcomes present.
    """
    arm = load_arm(case)
    checker = SelfCollisionChecker(arm)
    rng = np.random.default_rng(7)
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    sample = rng.uniform(lower, upper, size=(300, arm.n))
    every_pair = np.array([checker.in_collision(q) == () for q in sample])
    assert 0 < every_pair.sum() < len(sample)
    np.testing.assert_array_equal(checker.collision_free(sample), every_pair)


def test_always_colliding_pairs_are_the_overlaps_of_the_urdf() -> None:
    """Baxter's sleeve/elbow overlaps are found as always colliding; UR5 and Panda have none.

    The forearm sleeve overlaps the lower forearm in 184 of the 200 samples (92 %): found by
    the 90 % rule, where a 95 % one missed it and left Baxter no free start.

    With ``ignore_always_colliding`` those pairs are never reported, the others still are.
    """
    from rled_control.arm.collision import always_colliding_pairs
    from tests.arms import load_arm

    baxter = load_arm("baxter")
    always = always_colliding_pairs(baxter)
    assert ("right_lower_elbow", "right_upper_elbow_visual") in always
    assert ("right_lower_forearm", "right_upper_forearm_visual") in always
    assert always_colliding_pairs(load_arm("ur5")) == ()
    assert always_colliding_pairs(load_arm("panda")) == ()
    checker = SelfCollisionChecker(baxter, ignore_always_colliding=True)
    plain = SelfCollisionChecker(baxter)
    for q in np.random.default_rng(3).uniform(-1.0, 1.0, size=(20, baxter.n)):
        reported = set(checker.in_collision(q))
        assert not reported & set(always)
        assert reported == set(plain.in_collision(q)) - set(always)


def test_collides_agrees_with_in_collision():
    """The broad-phase yes/no check equals "some pair in collision" on a seeded Panda sample."""
    arm = load_arm("panda")
    checker = SelfCollisionChecker(arm)
    lower, upper = arm.lower_limits, arm.upper_limits
    sample = np.random.default_rng(3).uniform(lower, upper, size=(60, arm.n))
    answers = [checker.collides(q) for q in sample]
    assert answers == [bool(checker.in_collision(q)) for q in sample]
    assert any(answers) and not all(answers)


def test_a_security_margin_reports_pairs_closer_than_it() -> None:
    """With security_margin d a pair counts as colliding iff coal's distance is below d.

    Checked against ``pin.computeDistances`` on a seeded UR5 sample (configurations within
    0.1 mm of the margin skipped); a pair in ``margin_exempt`` is checked for contact only.
    """
    arm = load_arm("ur5")
    plain = SelfCollisionChecker(arm, ignore_always_colliding=True)
    margin = 0.02
    near = SelfCollisionChecker(arm, ignore_always_colliding=True, security_margin=margin)
    model, data = arm.pinocchio_model, plain._data
    compared = 0
    for q in np.random.default_rng(5).uniform(-np.pi, np.pi, size=(30, arm.n)):
        pin.computeDistances(
            model, data, plain._geometry, plain._geometry_data, arm.to_pinocchio(q)
        )
        distances = [r.min_distance for r in plain._geometry_data.distanceResults]
        if abs(min(distances) - margin) < 1e-4:
            continue
        compared += 1
        assert near.collides(q) == (min(distances) < margin)
        closer = {plain._pair_links[k] for k, d in enumerate(distances) if d < margin}
        assert set(near.in_collision(q)) == closer
        if closer and not plain.collides(q):  # near a contact, not in one
            exempt = SelfCollisionChecker(
                arm, ignore_always_colliding=True, security_margin=margin, margin_exempt=closer
            )
            assert not exempt.collides(q)
    assert compared > 25
    with pytest.raises(ValueError, match="security_margin"):
        SelfCollisionChecker(arm, security_margin=-1.0)
