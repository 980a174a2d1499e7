"""biarticular: dynamics, adaptive control and muscle-force distribution of a
muscle-driven two-link arm (Dong, Luo & Nagano 2011), verified against Pinocchio.

Layout, top-down (each module depends only on those above it; the full
table with each module's concept is docs/architecture.md):

    errors, model -> dynamics -> plant, verification
    -> muscle_file, muscle_path, muscle_kernel, muscle_check
    -> muscles (geometry), hill (muscle model) -> distribution (package)
    -> static_optimization (package)
    -> trajectory, control, adaptation_kernels, adaptation -> scenario
    -> result, loop, simulation -> reproduce -> viz (package) -> export (package)
    -> sweep (package) -> cli (package)

Units are SI and radians everywhere.
"""

from . import dynamics, hill
from .adaptation import BaseAdaptation, NoAdaptation, PaperAdaptation
from .control import SlidingModeController
from .distribution import (
    Distribution,
    Distributor,
    PseudoInverseDistributor,
    QPDistributor,
    distribute,
)
from .errors import (
    ConstraintViolation,
    InfeasibleTorque,
    ModelError,
    SimulationDiverged,
    SimulationInterrupted,
)
from .export import export_mjcf, export_model, export_osim
from .loop import ControlLoop
from .model import Arm, ArmParams, default_urdf, example_robot_urdf, load_arm
from .model_verification import verify_model
from .muscles import MuscleSet, load_muscles
from .osim import import_osim
from .scenario import Scenario
from .simulation import Result, simulate
from .static_optimization import StaticOptimization
from .sweep import Sweep, SweepReport, run_sweep
from .trajectory import BendStretch, MultiSine
from .verification import VerificationReport, verify

__version__ = "0.1.0"

__all__ = [
    "Arm",
    "ArmParams",
    "BaseAdaptation",
    "BendStretch",
    "ConstraintViolation",
    "ControlLoop",
    "Distribution",
    "Distributor",
    "InfeasibleTorque",
    "ModelError",
    "MultiSine",
    "MuscleSet",
    "NoAdaptation",
    "PaperAdaptation",
    "PseudoInverseDistributor",
    "QPDistributor",
    "Result",
    "Scenario",
    "SimulationDiverged",
    "SimulationInterrupted",
    "SlidingModeController",
    "StaticOptimization",
    "Sweep",
    "SweepReport",
    "VerificationReport",
    "__version__",
    "default_urdf",
    "distribute",
    "dynamics",
    "example_robot_urdf",
    "export_mjcf",
    "export_model",
    "export_osim",
    "hill",
    "import_osim",
    "load_arm",
    "load_muscles",
    "run_sweep",
    "simulate",
    "verify",
    "verify_model",
]
