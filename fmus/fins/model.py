"""Cycle-averaged (quasi-steady) forces of the four Gen2 pectoral fins.

Per fin i in (LF, LB, RF, RB), with stroke-angle bias Phi_i (deg), curvature
kappa_i in [0, 1] and free-stream (relative surge) speed U (m/s):

    lift    f_L,i = k_lift Phi_i                                  (paper eq. 5, k_lift = -0.0038 N/deg)
    thrust  f_T,i = f_T0(kappa_i) + thrust_flow_slope U           (Fig. 6: linear in U)
    f_T0(k) = T_rev + b k + c k^2  through (0, T_rev), (kappa_balance, T_balance), (1, T_fwd)

f_T0 is the thrust-curvature law (6), lost in the paper's text, rebuilt as the
unique quadratic through the three points the paper states: full reverse gait
(kappa = 0) gives -0.7 N, the yaw test's forward gait at a 60 % reduced
curvature (kappa = 0.4) gives +0.7 N, full forward gait (kappa = 1) gives 1.76 N.

Eq. (5) gives f_L < 0 for Phi > 0 while section III.A says Phi = 45 deg on all
fins drives the vehicle down, so f_L is read as positive *upward*: in Fossen's
body axes (z down) fin i applies F_i = [f_T,i, 0, -f_L,i] at its centre of
pressure r_i = [x_i, y_i, z_P]; the body force and moment are the sums of F_i
and r_i x F_i. Commands outside the hardware's range saturate: kappa to [0, 1],
|Phi| to Phi_max.
"""
import math
from pathlib import Path

from ..common.parameters import DEFAULT_SET, load_specs, resolve

PARAMETER_FILE = Path(__file__).with_name("parameters.json")
SPECS = load_specs(PARAMETER_FILE)

FIN_NAMES = ("LF", "LB", "RF", "RB")
# the outputs' and inputs' names, made once: a step looks them up, not builds them
THRUST_NAMES = tuple(f"thrust_{fin}" for fin in FIN_NAMES)
LIFT_NAMES = tuple(f"lift_{fin}" for fin in FIN_NAMES)
STROKE_BIAS_NAMES = tuple(f"Phi_bias_{fin}" for fin in FIN_NAMES)
CURVATURE_NAMES = tuple(f"kappa_{fin}" for fin in FIN_NAMES)
BODY_FORCE_NAMES = ("X", "Y", "Z", "K", "M", "N")


def thrust_law_coefficients(T_rev, T_balance, kappa_balance, T_fwd):
    """(a, b, c) of f_T0(k) = a + b k + c k^2 through the three stated points, N."""
    rise_full = T_fwd - T_rev
    rise_balance = T_balance - T_rev
    c = (rise_balance - kappa_balance * rise_full) / (kappa_balance ** 2 - kappa_balance)
    b = rise_full - c
    return T_rev, b, c


def zero_thrust_curvature(a, b, c):
    """The curvature in [0, 1] at which the still-water thrust a + b k + c k^2 vanishes."""
    if c == 0:
        roots = [-a / b]
    else:
        discriminant = b * b - 4.0 * a * c
        if discriminant < 0:
            roots = []
        else:  # the root pair without cancellation: q = -(b + sign(b) sqrt(D)) / 2, k = q / c and a / q
            q = -0.5 * (b + math.copysign(math.sqrt(discriminant), b))
            roots = [q / c, a / q] if q != 0 else [0.0]
    real = [r for r in roots if -1e-12 <= r <= 1 + 1e-12]
    if not real:
        raise ValueError("the thrust-curvature law has no zero-thrust curvature in [0, 1]")
    return min(real)


def clip(value, low, high):
    """value limited to [low, high]: min(high, max(low, value)), NaN and signed zeros alike,
    without the two builtin calls (eight commands a step)."""
    value = value if value > low else low
    return value if value < high else high


class QuasiSteadyFins:
    """Cycle-averaged forces of four fins; parameters in ``parameters.json``."""

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        self.params = p = resolve(self.specs, overrides, parameter_set)
        self.coefficients = thrust_law_coefficients(
            p["thrust_reverse"], p["thrust_balance"], p["kappa_balance"], p["thrust_forward"])
        a, b, c = self.coefficients
        if b <= 0 or b + 2 * c <= 0:
            raise ValueError(
                f"parameters thrust_reverse = {p['thrust_reverse']}, thrust_balance = "
                f"{p['thrust_balance']}, kappa_balance = {p['kappa_balance']}, thrust_forward = "
                f"{p['thrust_forward']} give a thrust-curvature law that is not increasing on [0, 1]")
        # centres of pressure of LF LB RF RB as plain tuples: body_forces runs every step
        self.positions = ((p["x_F"], p["y_L"], p["z_P"]), (p["x_B"], p["y_L"], p["z_P"]),
                          (p["x_F"], p["y_R"], p["z_P"]), (p["x_B"], p["y_R"], p["z_P"]))

    def saturate(self, stroke_bias, curvature):
        """Commands clipped to the hardware range: |Phi| <= Phi_max (deg), kappa in [0, 1]."""
        limit = self.params["Phi_max"]
        return (tuple([clip(float(phi), -limit, limit) for phi in stroke_bias]),
                tuple([clip(float(kappa), 0.0, 1.0) for kappa in curvature]))

    def still_water_thrust(self, curvature):
        """f_T0(kappa), N, of one fin at curvature kappa (the rebuilt eq. 6)."""
        a, b, c = self.coefficients
        return a + b * curvature + c * curvature * curvature

    def fin_forces(self, stroke_bias, curvature, U):
        """Per-fin (thrust, lift) in N for the saturated commands; tuples of 4."""
        phi, kappa = self.saturate(stroke_bias, curvature)
        flow = self.params["thrust_flow_slope"] * U
        k_lift = self.params["k_lift"]
        thrust = self.still_water_thrust
        return tuple([thrust(k) + flow for k in kappa]), tuple([k_lift * f for f in phi])

    def body_forces(self, thrust, lift):
        """tau = [X Y Z K M N] about the body origin from per-fin thrust and lift:
        the sums of F_i = [f_T, 0, -f_L] and r_i x F_i."""
        X = Z = K = M = N = 0.0
        for (x, y, z), f_T, f_L in zip(self.positions, thrust, lift):
            Fz = -f_L
            X += f_T
            Z += Fz
            K += y * Fz              # (r x F)_x = y Fz - z Fy, Fy = 0
            M += z * f_T - x * Fz    # (r x F)_y = z Fx - x Fz
            N += -y * f_T            # (r x F)_z = x Fy - y Fx
        return (X, 0.0, Z, K, M, N)

    def outputs(self, stroke_bias, curvature, U):
        """Everything the FMU outputs, as a dict of floats (SI)."""
        return self.output_dict(*self.fin_forces(stroke_bias, curvature, U))

    def output_dict(self, thrust, lift):
        """Per-fin thrust and lift and the body forces they make, as a dict of floats."""
        tau = self.body_forces(thrust, lift)
        out = {}
        for thrust_name, lift_name, fin_thrust, fin_lift in zip(THRUST_NAMES, LIFT_NAMES, thrust, lift):
            out[thrust_name] = float(fin_thrust)
            out[lift_name] = float(fin_lift)
        out.update(zip(BODY_FORCE_NAMES, map(float, tau)))
        return out
