"""pythonfmu slave of the complete hydrodynamic vehicle (model in ``model_6dof_full.py``): the 6-DOF
vehicle's connectors, the same interface."""
from .model_6dof_full import SPECS, FullVehicle
from .slave import VehicleSlave


class FullVehicleSlave(VehicleSlave):
    """Gen2 hull with the full added-mass Coriolis matrix (Munk moment), hull cross-flow and lift, fin lift."""

    description = ("Gen2 four-pectoral-fin UUV, complete hydrodynamics: 6-DOF Fossen model with Lamb's added "
                   "mass and the full added-mass Coriolis matrix (Munk moment), hull cross-flow drag by strips, "
                   "hull viscous lift and the pectoral fins' normal force")
    specs = SPECS

    def make_model(self, values):
        return FullVehicle(**values)
