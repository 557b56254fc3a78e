"""elastic-pin: robots with elastic joints and antagonistic variable-stiffness actuation.

Pinocchio supplies the rigid arm (M(q), Coriolis, gravity, Jacobians); elastic-pin adds motor
states and transmissions (Zollo et al. 2005 eqs. 1-2; Palli et al. 2007 eqs. 1-3, 37-39), the
papers' controllers (``elastic_pin.control``), closed-loop analysis, and a digital-control
simulator. Typical use::

    import elastic_pin as ep
    robot = ep.load_robot("dexter")
    x0 = robot.rest_state(ep.robot_spec("dexter").start_configuration)
    result = ep.simulate(robot, None, x0, t_final=1.0)
"""

import os as _os
from typing import TYPE_CHECKING as _TYPE_CHECKING

# Pinocchio's parallel calls (a batch of runs) use OpenMP, whose idle threads spin by default:
# with another process on a core, each parallel call then waits for a thread that is not
# running (measured on 2 cores: 46 µs per Dexter state instead of 4.5). Passive waiting is the
# default here unless the environment chooses; it only applies when this import loads the
# OpenMP runtime (i.e. before anything else imports pinocchio).
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from ._version import __version__
from .arm import Arm, ToolKinematics, example_robot_data_dir, load_arm, robot_names
from .environment import ElasticWall, Environment
from .errors import (
    ControllerError,
    ElasticPinError,
    InvalidArgument,
    JointLimitError,
    MeshFallbackWarning,
    MissingDependency,
    ParameterFileError,
    SimulationDiverged,
    SimulationInterrupted,
    SingularDecoupling,
    StepLimitError,
    SweepInterrupted,
    UnknownFrame,
    UnknownOption,
    UnknownRobot,
    URDFError,
    WorkingRangeError,
)
from .models import (
    ActuatedRobot,
    AntagonisticRobot,
    AntagonisticState,
    ElasticJointRobot,
    ElasticJointState,
    Friction,
    Linearization,
    Measurement,
    StateLayout,
    robot_variants,
)
from .robot_schema import validate_robot_file
from .robots import RobotSpec, load_robot, robot_spec
from .simulation import (
    RK4,
    Adaptive,
    BatchedLaw,
    BatchResult,
    Exponential,
    JointLimitContact,
    JointStops,
    SimulationResult,
    continue_simulation,
    is_batched,
    load_result,
    simulate,
    simulate_batch,
)
from .simulation.protocols import FORMER_NAMES as _FORMER_NAMES
from .simulation.protocols import former_name as _former_name
from .sweeps import sweep
from .transmissions import (
    CustomSpring,
    ExponentialSpring,
    LinearSpring,
    QuadraticSpring,
    SinhSpring,
    TransmissionElement,
    WorkingRange,
)
from .urdf_source import MeshReference, URDFSource, read_urdf

__all__ = [
    "RK4",
    "ActuatedRobot",
    "Adaptive",
    "AntagonisticRobot",
    "AntagonisticState",
    "Arm",
    "BatchResult",
    "BatchedLaw",
    "ControllerError",
    "CustomSpring",
    "ElasticJointRobot",
    "ElasticJointState",
    "ElasticPinError",
    "ElasticWall",
    "Environment",
    "Exponential",
    "ExponentialSpring",
    "Friction",
    "InvalidArgument",
    "JointLimitContact",
    "JointLimitError",
    "JointStops",
    "LinearSpring",
    "Linearization",
    "Measurement",
    "MeshFallbackWarning",
    "MeshReference",
    "MissingDependency",
    "ParameterFileError",
    "QuadraticSpring",
    "RobotSpec",
    "SimulationDiverged",
    "SimulationInterrupted",
    "SimulationResult",
    "SingularDecoupling",
    "SinhSpring",
    "StateLayout",
    "StepLimitError",
    "SweepInterrupted",
    "ToolKinematics",
    "TransmissionElement",
    "URDFError",
    "URDFSource",
    "UnknownFrame",
    "UnknownOption",
    "UnknownRobot",
    "WorkingRange",
    "WorkingRangeError",
    "__version__",
    "continue_simulation",
    "example_robot_data_dir",
    "is_batched",
    "load_arm",
    "load_result",
    "load_robot",
    "read_urdf",
    "robot_names",
    "robot_spec",
    "robot_variants",
    "simulate",
    "simulate_batch",
    "sweep",
    "validate_robot_file",
]

# The presentation layer is optional and heavy (meshcat, matplotlib): it is imported on first
# use, `ep.Viewer`, `ep.export_html`, `ep.viz`, `ep.plots` (and the former `ep.viewer`), never by
# `import elastic_pin`.
_LAZY = {"Viewer": "viz", "export_html": "viz"}
_LAZY_MODULES = ("viz", "plots", "viewer")

if _TYPE_CHECKING:
    from . import plots as plots
    from . import viewer as viewer
    from . import viz as viz
    from .viz import Viewer as Viewer
    from .viz import export_html as export_html


def __getattr__(name: str) -> object:
    import importlib

    if name in _FORMER_NAMES:  # renamed protocols: a DeprecationWarning, then the object
        return _former_name(name, __name__)
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    if name in _LAZY_MODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
