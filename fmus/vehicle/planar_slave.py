"""pythonfmu slave of the planar vehicle (model in ``planar.py``): the same connectors as the 6-DOF one."""
from .planar import SPECS, PlanarVehicle
from .slave import VehicleSlave


class PlanarVehicleSlave(VehicleSlave):
    """Gen2 hull in the horizontal plane (surge, sway, yaw), exact for planar motion."""

    description = ("Gen2 four-pectoral-fin UUV in the horizontal plane: surge, sway and yaw of the "
                   "6-DOF Fossen model, exact while the motion stays planar")
    specs = SPECS

    def make_model(self, values):
        return PlanarVehicle(**values)
