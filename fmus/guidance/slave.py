"""Slave of the set-point guidance (model in ``model.py``)."""
from ..common.slave import BlockSlave, Port
from .model import SPECS, SetPoints

NAVIGATION_INPUTS = (Port("north", "m", "vehicle position towards north, earth axes"),
                     Port("east", "m", "vehicle position towards east, earth axes"))
COMMAND_OUTPUTS = (
    Port("z_cmd", "m", "commanded depth"), Port("psi_cmd", "rad", "commanded heading"),
    Port("u_cmd", "m/s", "commanded forward speed"),
    Port("guided", "1", "1: the controller follows z_cmd, psi_cmd, u_cmd; 0: its own set points"))


class GuidanceSlave(BlockSlave):
    """Guidance between navigation and the controller; this variant leaves the set points to the controller."""

    description = ("Gen2 guidance, set points: the controller keeps its own set points z_com, psi_com, u_com "
                   "(guided = 0; the command outputs are zero)")
    specs = SPECS
    inputs = NAVIGATION_INPUTS
    outputs = COMMAND_OUTPUTS

    def make_model(self, values):
        return SetPoints(**values)

    def evaluate(self, initializing):
        if initializing:  # the first sample, from the position at the start time (held until the next)
            return self.model.sample(self.start_time, **self.input_values)
        return self.model.outputs()

    def advance(self, t, h):
        self.model.sample(t, **self.input_values)
