"""rled-control: SP-ID regulation of rigid-link electrically-driven robot arms.

Implements Liu & Poignet, "SP-ID Regulation of Rigid-Link Electrically-Driven Robots with
Uncertain Kinematics", for any serial URDF arm loaded through Pinocchio.

The layers, each its own module: :class:`ArmModel` (the arm from a URDF),
:class:`KinematicRegressor` (Y_J of its chain), :class:`Actuators` and :class:`RLEDPlant`
(the plant), :class:`SelfCollisionChecker` (self-collision of the arm's links),
:class:`SPIDController` (the paper's law, with an optional composite kinematic term; the
baselines are in :mod:`rled_control.controllers`), :func:`run_closed_loop` with its
:class:`SimulationSettings` (the simulation; :class:`Camera` for an X that comes late,
:func:`run_setpoints` for a sequence of targets), :class:`SimulationResult` with its
:class:`RunRecord` (what was run), :class:`Scenario` / :func:`load_scenario` /
:func:`simulate` (YAML entry points), :func:`scenario_from_arm` (a complete scenario for any
arm and target by the default rules), :func:`compare` (several controllers on one scenario),
:func:`check_stability` (the paper's conditions and the local test) and
:mod:`rled_control.viz` (meshcat playback, imported on demand).

Your own controller, with no edit to the package (``docs/your_controller.md``):
:class:`CascadeController` (a desired-current law followed by the toolkit's PI current loop),
its section :class:`CascadeSection` with gains declared as :data:`JointGain` /
:data:`TaskGain` fields of a :class:`ConfigSection`, :func:`cascade_controller_type`, and
:func:`register_controller`; :func:`load_plugin` imports a plug-in file or module (the CLI's
``--plugin``), and installed packages register through the entry-point group
``rled_control.controllers``.
"""

from rled_control import _moved
from rled_control.analysis.comparison import Comparison, compare
from rled_control.analysis.stability import StabilityReport, check_stability
from rled_control.arm.collision import SelfCollisionChecker
from rled_control.arm.model import ArmModel
from rled_control.config.plugins import PluginError, load_plugin
from rled_control.config.registry import ControllerType, register_controller
from rled_control.config.values import ConfigSection
from rled_control.controllers import SPIDBounds, SPIDController, SPIDEstimates, SPIDGains
from rled_control.controllers.cascade_base import CascadeController
from rled_control.controllers.cascade_base_config import (
    CascadeSection,
    JointGain,
    TaskGain,
    cascade_controller_type,
)
from rled_control.controllers.parts.saturation import LinearSaturation, Tanh, get_saturation
from rled_control.design.from_arm import scenario_from_arm
from rled_control.errors import RLEDControlError, RLEDControlWarning
from rled_control.integration.settings import SimulationSettings
from rled_control.kinematics import KinematicRegressor
from rled_control.plant.actuators import Actuators
from rled_control.plant.camera import Camera
from rled_control.plant.rled_plant import Measurement, RLEDPlant
from rled_control.results.record import RunRecord
from rled_control.results.result import SimulationResult
from rled_control.results.summary import RunSummary, summarize
from rled_control.scenario import Scenario, load_scenario, simulate
from rled_control.simulation.run import MeasurementNoise, run_closed_loop
from rled_control.simulation.setpoints import run_setpoints

__all__ = [
    "Actuators",
    "ArmModel",
    "Camera",
    "CascadeController",
    "CascadeSection",
    "Comparison",
    "ConfigSection",
    "ControllerType",
    "JointGain",
    "KinematicRegressor",
    "LinearSaturation",
    "Measurement",
    "MeasurementNoise",
    "PluginError",
    "RLEDControlError",
    "RLEDControlWarning",
    "RLEDPlant",
    "RunRecord",
    "RunSummary",
    "SPIDBounds",
    "SPIDController",
    "SPIDEstimates",
    "SPIDGains",
    "Scenario",
    "SelfCollisionChecker",
    "SimulationResult",
    "SimulationSettings",
    "StabilityReport",
    "TaskGain",
    "Tanh",
    "cascade_controller_type",
    "check_stability",
    "compare",
    "get_saturation",
    "load_plugin",
    "load_scenario",
    "register_controller",
    "run_closed_loop",
    "run_setpoints",
    "scenario_from_arm",
    "simulate",
    "summarize",
]
__version__ = "0.1.0"

_moved.install()
