"""Values kept per arm content (rled_control.arm.derived): served again, never served stale."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from rled_control import ArmModel
from rled_control.arm import collision, derived
from rled_control.arm.collision import SelfCollisionChecker, always_colliding_pairs
from rled_control.arm.model import COLLISION_GEOMETRY
from rled_control.design import from_arm
from rled_control.design.from_arm import start_candidates

from .test_collision import TURNTABLE_URDF


def cube_stl(half: float) -> str:
    """An ASCII STL cube of half-size ``half`` centred at the origin (12 triangles)."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * half
    faces = [
        (0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
        (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3),
    ]  # fmt: skip
    lines = ["solid cube"]
    for face in faces:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {' '.join(str(v) for v in corners[k])}" for k in face]
        lines += ["endloop", "endfacet"]
    return "\n".join([*lines, "endsolid cube", ""])


MESH_URDF = """<robot name='meshed'>
  <link name='base'><collision><origin xyz='0.6 0 0'/><geometry><box size='0.2 0.2 0.2'/>
  </geometry></collision></link>
  <link name='link1'/>
  <link name='link2'><collision><origin xyz='0.2 0 0'/><geometry><mesh filename='cube.stl'/>
  </geometry></collision></link>
  <link name='tip'/>
  <joint name='j1' type='revolute'><parent link='base'/><child link='link1'/>
    <axis xyz='0 0 1'/><limit lower='-3.2' upper='3.2' effort='1' velocity='1'/></joint>
  <joint name='j2' type='prismatic'><parent link='link1'/><child link='link2'/>
    <axis xyz='1 0 0'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>
  <joint name='fixed_tip' type='fixed'><parent link='link2'/><child link='tip'/></joint>
</robot>
"""


@pytest.fixture(autouse=True)
def empty_caches() -> None:
    """Every test starts with empty process caches."""
    for cache in (
        COLLISION_GEOMETRY,
        collision.ALWAYS_COLLIDING,
        from_arm.START_CANDIDATES,
    ):
        cache.clear()


def test_content_key_is_the_arm_content(tmp_path: Path) -> None:
    """Two loadings of one file share a key; another text, tip or gravity is another key."""
    path = tmp_path / "turntable.urdf"
    path.write_text(TURNTABLE_URDF)
    first = ArmModel.from_urdf(path, tip="tip", task_axes="xy")
    again = ArmModel.from_urdf(path, tip="tip", task_axes="xy")
    assert first is not again and derived.content_key(first) == derived.content_key(again)
    other_tip = ArmModel.from_urdf(path, tip="link2", task_axes="xy")
    other_gravity = ArmModel.from_urdf(path, tip="tip", task_axes="xy", gravity=(0, -9.81, 0))
    path.write_text(TURNTABLE_URDF.replace("upper='1'", "upper='0.9'"))
    other_text = ArmModel.from_urdf(path, tip="tip", task_axes="xy")
    keys = {derived.content_key(arm) for arm in (first, other_tip, other_gravity, other_text)}
    assert len(keys) == 4


def test_start_candidates_are_computed_once_per_content(tmp_path: Path) -> None:
    """A fresh arm of the same file gets the same candidates without a new sample; copies."""
    path = tmp_path / "turntable.urdf"
    path.write_text(TURNTABLE_URDF)
    first = start_candidates(ArmModel.from_urdf(path, tip="tip", task_axes="xy"))
    first[:] = 0.0  # the caller's copy: the cache keeps its own
    cache = from_arm.START_CANDIDATES
    misses = cache.misses
    again = start_candidates(ArmModel.from_urdf(path, tip="tip", task_axes="xy"))
    assert cache.misses == misses and cache.hits == 1
    fresh, _ = from_arm._sample_start_candidates(
        ArmModel.from_urdf(path, tip="tip", task_axes="xy"), 0
    )
    np.testing.assert_array_equal(again, fresh)
    assert (
        start_candidates(ArmModel.from_urdf(path, tip="tip", task_axes="xy"), seed=1).shape[1] == 2
        and cache.misses == misses + 1
    )  # another seed is another sample


def test_a_changed_urdf_is_not_served_stale(tmp_path: Path) -> None:
    """Rewriting the URDF at the same path: candidates and pairs are those of the new text."""
    path = tmp_path / "turntable.urdf"
    path.write_text(TURNTABLE_URDF)
    old = ArmModel.from_urdf(path, tip="tip", task_axes="xy")
    old_candidates = start_candidates(old)
    assert always_colliding_pairs(old) == ()
    # the slider's range shrinks, and its cube grows over the base cube at every position
    path.write_text(
        TURNTABLE_URDF.replace("lower='-1' upper='1'", "lower='0.3' upper='0.35'").replace(
            "box size='0.1 0.1 0.1'", "box size='2.6 2.6 2.6'"
        )
    )
    new = ArmModel.from_urdf(path, tip="tip", task_axes="xy")
    new_candidates = start_candidates(new)
    assert np.all(new_candidates[:, 1] >= 0.3) and np.any(old_candidates[:, 1] < 0.3)
    expected = collision._sample_always_colliding(
        ArmModel.from_urdf(path, tip="tip", task_axes="xy")
    )
    assert always_colliding_pairs(new) == expected and ("base", "link2") in expected


def test_a_changed_mesh_file_is_not_served_stale(tmp_path: Path) -> None:
    """The same URDF text with a mesh file rewritten: the geometry is loaded again."""
    (tmp_path / "cube.stl").write_text(cube_stl(0.05))
    path = tmp_path / "meshed.urdf"
    path.write_text(MESH_URDF)
    touching = (0.0, 0.3)  # the slider's cube centre at x = 0.5, the base cube's face at 0.5
    small = SelfCollisionChecker(ArmModel.from_urdf(path, tip="tip", task_axes="xy"))
    assert small.in_collision(touching) == (("base", "link2"),)
    assert small.in_collision((0.0, 0.0)) == ()  # centre at x = 0.2: 0.25 m from the face
    same = SelfCollisionChecker(ArmModel.from_urdf(path, tip="tip", task_axes="xy"))
    assert COLLISION_GEOMETRY.hits == 1 and same.in_collision((0.0, 0.0)) == ()
    (tmp_path / "cube.stl").write_text(cube_stl(0.35))
    stamp = os.stat(tmp_path / "cube.stl")
    os.utime(tmp_path / "cube.stl", ns=(stamp.st_atime_ns, stamp.st_mtime_ns + 10**9))
    large = SelfCollisionChecker(ArmModel.from_urdf(path, tip="tip", task_axes="xy"))
    assert large.in_collision((0.0, 0.0)) == (("base", "link2"),)  # 0.35 m reaches past the face
