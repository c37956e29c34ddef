"""knit_sim: Dynamic Material Spline (DMS) mechanics engine -- pure numpy/scipy, no rclpy."""
from .errors import KnitSimError, MaterialError, ModelError, SimulationError
from .material import Material, Yarn, WOOL
from .discretization import Discretization, MassMatrix
from .model import Model, State, IntegratorOptions, INTEGRATORS
from .effects import EFFECTS, StepContext
from .integrators import step, Simulator, StepInfo, project
from .interop import binding_specs, yarns_from_rest_state

__all__ = [
    "KnitSimError", "MaterialError", "ModelError", "SimulationError", "Material", "Yarn", "WOOL", "Model",
    "State", "IntegratorOptions", "INTEGRATORS", "Discretization", "MassMatrix", "EFFECTS",
    "StepContext", "step", "Simulator", "StepInfo", "project",
    "binding_specs", "yarns_from_rest_state",
]
