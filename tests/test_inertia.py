"""The inertia sanity check: which <inertial> tensors warn on loading, and what the warning says."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from rled_control import ArmModel
from rled_control.arm.inertia import TRIANGLE_TOLERANCE, inertia_problems
from rled_control.arm.urdf import parse_urdf
from rled_control.errors import InertiaWarning, RLEDControlWarning

from .arms import ARM_CASES, PAPER_URDF

ENTRIES = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def inertia_xml(tensor: np.ndarray, mass: float = 1.0) -> str:
    """An <inertial> element with the given 3×3 tensor."""
    values = dict(zip(ENTRIES, tensor[np.triu_indices(3)], strict=True))
    attributes = " ".join(f"{name}='{float(value)!r}'" for name, value in values.items())
    return f"<inertial><mass value='{mass!r}'/><inertia {attributes}/></inertial>"


def two_link_urdf(tensor_1: np.ndarray, tensor_2: np.ndarray, mass_2: float = 1.0) -> str:
    """A 2R arm whose links carry the given inertia tensors."""
    joint = (
        "<joint name='{0}' type='revolute'><parent link='{1}'/><child link='{2}'/>"
        "<origin xyz='0 0 0.5'/><axis xyz='0 1 0'/>"
        "<limit lower='-3' upper='3' effort='10' velocity='2'/></joint>"
    )
    return (
        "<robot name='two'><link name='base'/>"
        f"<link name='upper'>{inertia_xml(tensor_1)}</link>"
        f"<link name='fore'>{inertia_xml(tensor_2, mass_2)}</link>"
        f"<link name='tip'/>{joint.format('shoulder', 'base', 'upper')}"
        f"{joint.format('elbow', 'upper', 'fore')}"
        "<joint name='tip_joint' type='fixed'><parent link='fore'/><child link='tip'/>"
        "<origin xyz='0 0 0.5'/></joint></robot>"
    )


def rotated(moments: tuple[float, float, float], seed: int = 0) -> np.ndarray:
    """R diag(moments) Rᵀ for a seeded random rotation R: a tensor with known eigenvalues."""
    rotation, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return rotation @ np.diag(moments) @ rotation.T


GOOD = rotated((0.02, 0.03, 0.04))


def load(tmp_path: Path, text: str) -> tuple[ArmModel, list[InertiaWarning]]:
    """Load the URDF text as an arm (tip, axes xz); return it and the InertiaWarnings issued."""
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arm = ArmModel.from_urdf(path, tip="tip", task_axes="xz")
    return arm, [w.message for w in caught if isinstance(w.message, InertiaWarning)]


def test_triangle_inequality_violation_warns_naming_the_link(tmp_path: Path) -> None:
    """A link with principal moments (1, 1, 3) (1 + 1 < 3) warns once, naming it and its values.

    The tensor is rotated, so the warning's principal moments (eigenvalues) must come back as
    the diagonal the tensor was built from.
    """
    arm, caught = load(tmp_path, two_link_urdf(GOOD, rotated((0.01, 0.01, 0.03), seed=1)))
    assert len(caught) == 1
    warning = caught[0]
    assert isinstance(warning, RLEDControlWarning) and isinstance(warning, UserWarning)
    assert warning.link == "fore" and warning.source == str(arm.urdf_path)
    np.testing.assert_allclose(warning.principal_moments, (0.01, 0.01, 0.03), rtol=1e-9)
    assert len(warning.problems) == 1 and "triangle inequality" in warning.problems[0]
    assert "link 'fore'" in str(warning) and "short by 33.33% of the largest" in str(warning)
    assert [problem.link for problem in arm.inertia_problems] == ["fore"]


@pytest.mark.parametrize(
    ("moments", "mass", "fragment"),
    [
        ((0.0, 0.02, 0.02), 1.0, "the smallest zero (a rod"),
        ((0.0, 0.0, 0.0), 0.5, "(a point mass)"),
        ((-0.001, 0.02, 0.021), 1.0, "one negative"),
    ],
)
def test_tensor_not_positive_definite_warns(
    tmp_path: Path, moments: tuple[float, float, float], mass: float, fragment: str
) -> None:
    """A rod, a point mass and a negative moment each warn that the tensor is not PD."""
    _, caught = load(tmp_path, two_link_urdf(GOOD, rotated(moments, seed=2), mass_2=mass))
    assert [w.link for w in caught] == ["fore"]
    assert "not positive definite" in caught[0].problems[0] and fragment in caught[0].problems[0]


def test_one_warning_per_link_lists_every_problem(tmp_path: Path) -> None:
    """Two bad links warn once each; a link with both problems lists both in one warning."""
    both = np.diag((-0.01, 0.02, 0.02))  # negative moment, and -0.01 + 0.02 < 0.02
    _, caught = load(tmp_path, two_link_urdf(np.diag((0.01, 0.01, 0.05)), both))
    assert [w.link for w in caught] == ["upper", "fore"]
    assert len(caught[1].problems) == 2
    assert "not positive definite" in caught[1].problems[0]
    assert "triangle inequality" in caught[1].problems[1]


def test_triangle_tolerance_is_relative_to_the_largest_moment(tmp_path: Path) -> None:
    """A flat body (1 + 2 = 3) passes; 3 → 3·(1 + 3 × tol) warns, 3·(1 + tol / 3) does not."""
    for largest, warns in ((3.0, False), (3.0 * (1 + TRIANGLE_TOLERANCE / 3), False)):
        _, caught = load(tmp_path, two_link_urdf(GOOD, np.diag((1.0, 2.0, largest))))
        assert bool(caught) == warns
    _, caught = load(
        tmp_path, two_link_urdf(GOOD, np.diag((1.0, 2.0, 3.0 * (1 + 3 * TRIANGLE_TOLERANCE))))
    )
    assert [w.link for w in caught] == ["fore"]


def test_massless_frames_and_the_paper_arm_do_not_warn(tmp_path: Path) -> None:
    """An all-zero <inertial> (a frame) is not checked; the paper's slender links are PD."""
    text = two_link_urdf(GOOD, GOOD).replace(
        "<link name='tip'/>", f"<link name='tip'>{inertia_xml(np.zeros((3, 3)), mass=0.0)}</link>"
    )
    _, caught = load(tmp_path, text)
    assert caught == []
    assert inertia_problems(parse_urdf(PAPER_URDF.read_text())) == ()


def test_the_warning_points_at_the_caller(tmp_path: Path) -> None:
    """The warning's location is the first frame outside rled-control: this test file."""
    path = tmp_path / "arm.urdf"
    path.write_text(two_link_urdf(np.diag((0.01, 0.01, 0.05)), GOOD))
    with pytest.warns(InertiaWarning, match="link 'upper'") as record:
        ArmModel.from_urdf(path, tip="tip", task_axes="xz")
    assert record[0].filename == __file__


#: The test arms that warn, and the links each names (point masses and a rod; see the report).
EXPECTED_WARNINGS = {
    "so101": ["gripper_frame_link"],
    "finger_edu": ["finger_lower_link"],
    "baxter": ["left_gripper", "right_gripper"],
}


def test_test_arms_warn_exactly_where_their_urdf_has_a_degenerate_tensor() -> None:
    """Every arm of tests/arms.py loads without warning, except the three named here.

    Those three write zero moments on purpose: so101 and baxter point masses on their gripper
    frames, finger_edu a rod for its lower link.
    """
    for case, kwargs in ARM_CASES.items():
        kwargs = dict(kwargs)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if "urdf" in kwargs:
                ArmModel.from_urdf(kwargs.pop("urdf"), **kwargs)
            else:
                ArmModel.from_example_robot_data(**kwargs)
        links = [w.message.link for w in caught if isinstance(w.message, InertiaWarning)]
        assert links == EXPECTED_WARNINGS.get(case, []), case
