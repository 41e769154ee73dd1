"""Slave of the planar vehicle (model in ``model_planar.py``): the same connectors as the 6-DOF one."""
from .model_planar import SPECS, PlanarVehicle
from .slave import VehicleSlave

OUT_OF_PLANE = ("fin_Z", "fin_K", "fin_M", "ext_Z", "ext_K", "ext_M", "current_D")


class PlanarVehicleSlave(VehicleSlave):
    """Gen2 hull in the horizontal plane (surge, sway, yaw), exact for planar motion."""

    description = ("Gen2 four-pectoral-fin UUV in the horizontal plane: surge, sway and yaw of the "
                   "6-DOF Fossen model, exact while the motion stays planar")
    specs = SPECS

    def make_model(self, values):
        return PlanarVehicle(**values)

    _warned = False

    def advance(self, t, h):
        if not self._warned:
            ignored = [f"{n} = {self.input_values[n]:g}" for n in OUT_OF_PLANE if self.input_values[n] != 0.0]
            if ignored:
                self._warned = True
                self.log(f"{self.instance_name}: the planar vehicle ignores out-of-plane inputs "
                         f"(first at t = {t:g} s: {', '.join(ignored)}); the 6-DOF vehicle would leave "
                         "the plane", self.Status.warning)
        super().advance(t, h)
