"""Slave of the cycle-averaged fins (model in ``model.py``)."""
from ..common.slave import BlockSlave, Port
from .model import (
    BODY_FORCE_NAMES,
    CURVATURE_NAMES,
    FIN_NAMES,
    SPECS,
    STROKE_BIAS_NAMES,
    QuasiSteadyFins,
    thrust_law_coefficients,
    zero_thrust_curvature,
)

# inputs start in the hover gait (zero still-water thrust) of the default fins
HOVER_CURVATURE = zero_thrust_curvature(*thrust_law_coefficients(
    *(SPECS[n].default for n in ("thrust_reverse", "thrust_balance", "kappa_balance", "thrust_forward"))))

COMMAND_INPUTS = tuple(
    Port(f"Phi_bias_{fin}", "deg", f"stroke-angle bias of fin {fin} (saturates at +-Phi_max)")
    for fin in FIN_NAMES) + tuple(
    Port(f"kappa_{fin}", "1", f"curvature of fin {fin}: 0 full reverse gait, 1 full forward gait (saturates)",
         start=HOVER_CURVATURE) for fin in FIN_NAMES)
SPEED_INPUT = Port("U", "m/s", "free-stream speed: the vehicle's surge speed relative to the water")
INPUT_NAMES = tuple(p.name for p in COMMAND_INPUTS) + (SPEED_INPUT.name,)

FIN_OUTPUTS = tuple(
    Port(f"thrust_{fin}", "N", f"cycle-averaged thrust of fin {fin} along body x",
         depends_on=(f"kappa_{fin}", "U")) for fin in FIN_NAMES) + tuple(
    Port(f"lift_{fin}", "N", f"cycle-averaged lift of fin {fin}, positive upward (eq. 5 sign)",
         depends_on=(f"Phi_bias_{fin}",)) for fin in FIN_NAMES)
BODY_OUTPUTS = tuple(Port(name, unit, f"sum of fin forces/moments {name} about the body origin, body axes",
                          depends_on=INPUT_NAMES)
                     for name, unit in zip(BODY_FORCE_NAMES, ("N", "N", "N", "N.m", "N.m", "N.m")))


class FinsSlave(BlockSlave):
    """Four pectoral fins, cycle-averaged (quasi-steady) forces."""

    description = "Gen2 pectoral fins LF LB RF RB: cycle-averaged thrust (curvature, flow speed) and lift (stroke bias)"
    specs = SPECS
    inputs = COMMAND_INPUTS + (SPEED_INPUT,)
    outputs = FIN_OUTPUTS + BODY_OUTPUTS

    def make_model(self, values):
        return QuasiSteadyFins(**values)

    def evaluate(self, initializing):
        u = self.input_values
        return self.model.outputs([u[name] for name in STROKE_BIAS_NAMES], [u[name] for name in CURVATURE_NAMES],
                                  u["U"])

    def advance(self, t, h):
        pass  # quasi-steady: outputs follow the inputs at every communication point
