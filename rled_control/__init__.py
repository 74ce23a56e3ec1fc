"""rled-control: SP-ID regulation of rigid-link electrically-driven robot arms.

Implements Liu & Poignet, "SP-ID Regulation of Rigid-Link Electrically-Driven Robots with
Uncertain Kinematics", for any serial URDF arm loaded through Pinocchio.
"""

from rled_control.actuators import Actuators
from rled_control.errors import RLEDControlError
from rled_control.model import ArmModel
from rled_control.plant import Measurement, RLEDPlant

__all__ = ["Actuators", "ArmModel", "Measurement", "RLEDControlError", "RLEDPlant"]
__version__ = "0.1.0"
