"""Slave of the 6-DOF vehicle (model in ``model.py``)."""
from ..common.slave import BlockSlave, Port
from .model import FORCE_NAMES, SPECS, STATE_NAMES, Vehicle

FORCE_UNITS = ("N", "N", "N", "N.m", "N.m", "N.m")
STATE_UNITS = ("m", "m", "m", "rad", "rad", "rad", "m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
STATE_DESCRIPTIONS = ("north position", "east position", "down position (depth)",
                      "roll angle", "pitch angle", "yaw angle (heading, not wrapped)",
                      "surge velocity", "sway velocity", "heave velocity",
                      "roll rate", "pitch rate", "yaw rate")

FIN_INPUTS = tuple(Port(f"fin_{n}", u, f"fin force/moment {n} about the body origin, body axes")
                   for n, u in zip(FORCE_NAMES, FORCE_UNITS))
EXTERNAL_INPUTS = tuple(Port(f"ext_{n}", u, f"external force/moment {n} about the body origin, body axes")
                        for n, u in zip(FORCE_NAMES, FORCE_UNITS))
CURRENT_INPUTS = tuple(Port(f"current_{axis}", "m/s", f"water current velocity towards {word}, earth axes")
                       for axis, word in (("N", "north"), ("E", "east"), ("D", "down")))
ALL_INPUTS = tuple(p.name for p in FIN_INPUTS + EXTERNAL_INPUTS + CURRENT_INPUTS)
CURRENT_NAMES = tuple(p.name for p in CURRENT_INPUTS)

OUTPUTS = (
    tuple(Port(n, u, d) for n, u, d in zip(STATE_NAMES, STATE_UNITS, STATE_DESCRIPTIONS))
    + tuple(Port(n + "dot", u + "2", f"time derivative of {n}", depends_on=ALL_INPUTS)
            for n, u in zip(STATE_NAMES[6:], STATE_UNITS[6:]))
    + tuple(Port(f"a{axis}", "m/s2", f"inertial acceleration of the body origin along body {axis}",
                 depends_on=ALL_INPUTS) for axis in "xyz")
    + tuple(Port(f"f{axis}", "m/s2", f"specific force (acceleration minus gravity) along body {axis}",
                 depends_on=ALL_INPUTS) for axis in "xyz")
    + (Port("depth", "m", "depth of the body origin below the surface reference"),
       Port("u_r", "m/s", "surge speed relative to the water (the fins' free-stream speed)",
            depends_on=CURRENT_NAMES)))


FORCE_INPUTS = tuple((f"fin_{n}", f"ext_{n}") for n in FORCE_NAMES)


class VehicleSlave(BlockSlave):
    """Gen2 four-fin UUV hull: Fossen 6-DOF equations, RK4 inside the FMU."""

    description = "Gen2 four-pectoral-fin UUV: 6-DOF Fossen rigid body with added mass, drag and restoring forces"
    specs = SPECS
    inputs = FIN_INPUTS + EXTERNAL_INPUTS + CURRENT_INPUTS
    outputs = OUTPUTS

    def make_model(self, values):
        return Vehicle(**values)

    _step_forces = None  # the step's (tau, current), for the outputs after it: the inputs are the same

    def _forces(self):
        u = self.input_values
        return [u[fin] + u[ext] for fin, ext in FORCE_INPUTS], [u[name] for name in CURRENT_NAMES]

    def evaluate(self, initializing):
        forces, self._step_forces = self._step_forces or self._forces(), None
        return self.model.outputs(*forces)

    def advance(self, t, h):
        self._step_forces = forces = self._forces()
        self.model.step(h, *forces, t=t)
