"""Slave of the fin controller (model in ``model.py``)."""
from ..common.slave import BlockSlave, Port
from .model import FIN_NAMES, SPECS, Controller

SENSOR_INPUTS = (
    Port("depth", "m", "measured depth"), Port("roll", "rad", "measured roll angle"),
    Port("pitch", "rad", "measured pitch angle"), Port("heading", "rad", "measured heading"),
    Port("p", "rad/s", "measured roll rate"), Port("q", "rad/s", "measured pitch rate"),
    Port("r", "rad/s", "measured yaw rate"))
OPEN_LOOP_INPUTS = tuple(
    Port(f"Phi_cmd_{fin}", "deg", f"open-loop stroke-bias command of fin {fin}") for fin in FIN_NAMES) + tuple(
    Port(f"kappa_cmd_{fin}", "1", f"open-loop curvature command of fin {fin}",
         start=SPECS["kappa_hover"].default) for fin in FIN_NAMES)
GUIDANCE_INPUTS = (
    Port("z_cmd", "m", "guidance's commanded depth (read while guided = 1)"),
    Port("psi_cmd", "rad", "guidance's commanded heading (read while guided = 1)"),
    Port("u_cmd", "m/s", "guidance's commanded forward speed (read while guided = 1)"),
    Port("guided", "1", "1: the set points are z_cmd, psi_cmd, u_cmd; 0: the parameters z_com, psi_com, u_com"))
OUTPUTS = tuple(Port(f"Phi_bias_{fin}", "deg", f"stroke-angle bias command of fin {fin}") for fin in FIN_NAMES) \
    + tuple(Port(f"kappa_{fin}", "1", f"curvature command of fin {fin}",
                 start=SPECS["kappa_hover"].default) for fin in FIN_NAMES)
TUNABLE = tuple(name for name, spec in SPECS.items() if spec.variability == "tunable")


class ControllerSlave(BlockSlave):
    """Depth law (7) and heading law (8) of the Gen2 paper, sampled every Ts."""

    description = "Gen2 fin controller: depth/pitch/roll law (7) to stroke biases, heading law (8) to curvatures"
    specs = SPECS
    inputs = SENSOR_INPUTS + OPEN_LOOP_INPUTS + GUIDANCE_INPUTS
    outputs = OUTPUTS

    def make_model(self, values):
        return Controller(**values)

    def evaluate(self, initializing):
        if initializing:  # the first sample, from the inputs at the start time
            self.model.stroke_bias, self.model.curvature = self.model.compute(self.input_values)
        return self.model.outputs()

    def advance(self, t, h):
        changed = self.changed_tunables(TUNABLE)
        if changed:
            self.model.retune(changed)
        self.model.sample(t, self.input_values)
