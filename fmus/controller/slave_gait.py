"""Slave of the open-loop gait controller (model in ``model_gait.py``).

Same connectors as the paper controller (``slave.py``), plus the String
parameter ``gait``; the sensor inputs, *_cmd inputs and set points are
accepted and ignored.
"""
from .model_gait import SPECS, GaitController
from .slave import ControllerSlave


class GaitControllerSlave(ControllerSlave):
    """Fin commands from a schedule of steps and ramps (parameter ``gait``), sampled every Ts."""

    description = ("Gen2 open-loop gait controller: stroke biases and curvatures per fin from a schedule "
                   "of steps and ramps (String parameter gait), sampled every Ts; sensor inputs ignored")
    specs = SPECS

    def make_model(self, values):
        model = GaitController(**values)
        model.time = self.start_time  # the first sample, at initialization, is at the start time
        return model
