"""The arms every model-level identity is checked on, with the tip frame used for each.

``ARM_CASES`` maps a test id to the keyword arguments of
:meth:`rled_control.ArmModel.from_example_robot_data` (or ``urdf`` for a file of this repo).
"""

from __future__ import annotations

import warnings
from functools import cache
from pathlib import Path
from typing import Any

from rled_control import ArmModel
from rled_control.errors import InertiaWarning

REPO = Path(__file__).resolve().parent.parent
PAPER_URDF = REPO / "robots" / "urdf" / "liu_poignet_2link.urdf"

ARM_CASES: dict[str, dict[str, Any]] = {
    "ur3": {"name": "ur3", "tip": "tool0"},
    "ur5": {"name": "ur5", "tip": "tool0"},
    "ur10": {"name": "ur10", "tip": "tool0"},
    "panda": {"name": "panda", "tip": "panda_hand_tcp"},  # fingers are off the chain: locked
    "kinova": {"name": "kinova", "tip": "j2s6s200_end_effector"},  # continuous joints
    "xarm7": {"name": "xarm7", "tip": "link_eef"},
    "z1": {"name": "z1", "tip": "gripperStator"},
    "so101": {"name": "so101", "tip": "gripper_frame_link"},  # free flyer in its loader
    "finger_edu": {"name": "finger_edu", "tip": "finger_tip_link"},  # unaligned revolute
    "baxter": {"name": "baxter", "tip": "right_gripper"},  # a tree: right arm only
    "double_pendulum": {"name": "double_pendulum", "tip": "link2", "task_axes": "yz"},
    "asr_twodof": {"name": "asr_twodof", "tip": "Tip", "task_axes": "xy"},
    "paper": {
        "urdf": PAPER_URDF,
        "tip": "tip",
        "task_axes": "xy",
        "gravity": (0.0, -9.81, 0.0),
    },
}


@cache
def load_arm(case: str) -> ArmModel:
    """Load (once per test session) the arm of ``ARM_CASES[case]``.

    The inertia warnings of so101, finger_edu and baxter are silenced here: which links warn
    is checked by ``tests/test_inertia.py``.
    """
    kwargs = dict(ARM_CASES[case])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InertiaWarning)
        if "urdf" in kwargs:
            return ArmModel.from_urdf(kwargs.pop("urdf"), **kwargs)
        return ArmModel.from_example_robot_data(**kwargs)
