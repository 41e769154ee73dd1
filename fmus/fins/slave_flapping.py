"""Slave of the flapping (time-resolved) fins (model in ``model_flapping.py``).

Same connectors as the quasi-steady fins; the outputs are the forces averaged
over each communication step, so they change only in a step (fmi2DoStep, fmi3DoStep) (no direct
feedthrough) and the impulse given to the vehicle is exact for any step.
"""
from dataclasses import replace

from ..common.slave import BlockSlave
from .model import FIN_NAMES
from .model_flapping import SPECS, FlappingFins
from .slave import BODY_OUTPUTS, COMMAND_INPUTS, FIN_OUTPUTS, SPEED_INPUT


class FlappingFinsSlave(BlockSlave):
    """Four pectoral fins, stroke-resolved forces at the gait frequency."""

    description = ("Gen2 pectoral fins LF LB RF RB, time-resolved: cycle-averaged forces plus "
                   "stroke ripples at the gait frequency, averaged over each communication step")
    specs = SPECS
    inputs = COMMAND_INPUTS + (SPEED_INPUT,)
    outputs = tuple(replace(port, depends_on=()) for port in FIN_OUTPUTS + BODY_OUTPUTS)

    def make_model(self, values):
        return FlappingFins(**values)

    def _commands(self):
        u = self.input_values
        return ([u[f"Phi_bias_{f}"] for f in FIN_NAMES], [u[f"kappa_{f}"] for f in FIN_NAMES], u["U"])

    def evaluate(self, initializing):
        if initializing:  # the instantaneous forces at the start time
            self._last = self.model.outputs_over(*self._commands(), self.start_time, 0.0)
        return self._last

    def advance(self, t, h):
        self._last = self.model.outputs_over(*self._commands(), t, h)
