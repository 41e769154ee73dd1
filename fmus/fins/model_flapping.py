"""Time-resolved (flapping) forces of the four fins over the stroke cycle.

Each fin flaps at the gait frequency f_gait with its own phase phi_i, so its
stroke angle is theta_i(t) = 2 pi f_gait t + phi_i: a negative phase lags (the back
fins, phi = -pi/2, reach each stroke angle a quarter cycle after the front ones). Its forces are the
quasi-steady cycle averages of ``model.py`` plus zero-mean ripples shaped like
the CFD thrust history of the paper's Fig. 5 (two unequal thrust peaks per
cycle, one per stroke, with brief negative dips between them)::

    f_T,i(t) = f_T,avg(kappa_i, U) + T_r (c1 cos theta + c2 cos 2 theta + c4 cos 4 theta)
    f_L,i(t) = k_lift Phi_i + L_r sin theta

with T_r = thrust_ripple * thrust_forward and L_r = lift_ripple * |k_lift| Phi_max
(ripples relative to the fins' own strength, so Gen1's small fins ripple in proportion),

so the cycle averages are exactly the quasi-steady values for the same
kappa, Phi_bias and flow speed. The FMU outputs the *mean over each
communication step* of these forces (the harmonics integrate in closed form):
the impulse handed to the vehicle is exact for any step, and the waveform is
resolved when the step is short against its highest harmonic, 4 f_gait
(7.2 Hz at 1.8 Hz): a step of 10 ms or less (about 14 samples per period of
that harmonic) shows the stroke shape; longer steps still give the right mean.
"""
import math
from pathlib import Path

from ..common.parameters import DEFAULT_SET, load_specs
from .model import FIN_NAMES, QuasiSteadyFins
from .model import SPECS as QUASI_STEADY_SPECS

FLAPPING_FILE = Path(__file__).with_name("parameters_flapping.json")
SPECS = {**QUASI_STEADY_SPECS, **load_specs(FLAPPING_FILE)}
HARMONICS = ((1, "c1"), (2, "c2"), (4, "c4"))


class FlappingFins(QuasiSteadyFins):
    """Quasi-steady fins plus stroke-resolved ripples; parameters in parameters.json and parameters_flapping.json."""

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        super().__init__(parameter_set, **overrides)
        p = self.params
        self.omega = 2.0 * math.pi * p["f_gait"]
        self.phases = tuple(p[f"phase_{fin}"] for fin in FIN_NAMES)

    def ripple_means(self, t0, h):
        """Mean over [t0, t0 + h] of the thrust and lift ripple shapes (unit amplitude), per fin."""
        p = self.params
        angles = [self.omega * t0 + phase for phase in self.phases]
        wh = self.omega * h
        thrust, lift = [], []
        for a in angles:
            total = 0.0
            for k, name in HARMONICS:
                if h > 0:
                    total = total + p[name] * (math.sin(k * (a + wh)) - math.sin(k * a)) / (k * self.omega * h)
                else:
                    total = total + p[name] * math.cos(k * a)
            thrust.append(total)
            lift.append(-(math.cos(a + wh) - math.cos(a)) / wh if h > 0 else math.sin(a))
        return tuple(thrust), tuple(lift)

    def fin_forces_over(self, stroke_bias, curvature, U, t0, h):
        """Per-fin (thrust, lift), N, averaged over [t0, t0 + h] (h = 0: the instantaneous values)."""
        thrust, lift = self.fin_forces(stroke_bias, curvature, U)
        thrust_shape, lift_shape = self.ripple_means(t0, h)
        p = self.params
        thrust_ripple = p["thrust_ripple"] * p["thrust_forward"]
        lift_ripple = p["lift_ripple"] * abs(p["k_lift"]) * p["Phi_max"]
        return (tuple(f + thrust_ripple * s for f, s in zip(thrust, thrust_shape)),
                tuple(f + lift_ripple * s for f, s in zip(lift, lift_shape)))

    def outputs_over(self, stroke_bias, curvature, U, t0, h):
        """The FMU outputs averaged over [t0, t0 + h], as a dict of floats (SI)."""
        thrust, lift = self.fin_forces_over(stroke_bias, curvature, U, t0, h)
        return self.output_dict(thrust, lift)
