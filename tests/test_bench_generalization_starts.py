"""benchmarks/bench_generalization.py's given starts: drawn again while in self-collision."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from rled_control.arm.collision import SelfCollisionChecker

from .arms import load_arm

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_generalization  # noqa: E402


def test_a_given_start_in_collision_is_drawn_again() -> None:
    """UR5, target draws 40-42: a first draw in collision is replaced by a free later one.

    The first draw of each target's generator is the start the benchmark used before; where
    it collides, the start returned is free, counts its redraws, and is the draw of the same
    seeded generator at that count (the run repeats); a free first draw is kept as it is.
    """
    arm = load_arm("ur5")
    checker = SelfCollisionChecker(arm, ignore_always_colliding=True)
    redrawn_any = False
    for target in (40, 41, 42):
        rng = np.random.default_rng(5000 + target)
        draws = [
            bench_generalization._middle(arm, rng) for _ in range(bench_generalization.GIVEN_DRAWS)
        ]
        q0, redrawn = bench_generalization.given_start(arm, target)
        assert not checker.collides(q0)
        np.testing.assert_array_equal(q0, draws[redrawn])
        assert all(checker.collides(q) for q in draws[:redrawn])
        redrawn_any |= redrawn > 0
    assert redrawn_any  # the case the rule is for occurs in this draw
