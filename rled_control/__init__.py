"""rled-control: SP-ID regulation of rigid-link electrically-driven robot arms.

Implements Liu & Poignet, "SP-ID Regulation of Rigid-Link Electrically-Driven Robots with
Uncertain Kinematics", for any serial URDF arm loaded through Pinocchio.
"""

from rled_control.errors import RLEDControlError
from rled_control.model import ArmModel

__all__ = ["ArmModel", "RLEDControlError"]
__version__ = "0.1.0"
