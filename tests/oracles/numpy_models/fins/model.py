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
from pathlib import Path

import numpy as np

import fmus
from fmus.common.parameters import DEFAULT_SET, load_specs, resolve

BLOCKS_DIR = Path(fmus.__file__).resolve().parent  # the live parameter files

PARAMETER_FILE = BLOCKS_DIR / "fins" / "parameters.json"
SPECS = load_specs(PARAMETER_FILE)

FIN_NAMES = ("LF", "LB", "RF", "RB")


def thrust_law_coefficients(T_rev, T_balance, kappa_balance, T_fwd):
    """(a, b, c) of f_T0(k) = a + b k + c k^2 through the three stated points, N."""
    rise_full = T_fwd - T_rev
    rise_balance = T_balance - T_rev
    c = (rise_balance - kappa_balance * rise_full) / (kappa_balance ** 2 - kappa_balance)
    b = rise_full - c
    return T_rev, b, c


def zero_thrust_curvature(a, b, c):
    """The curvature in [0, 1] at which the still-water thrust a + b k + c k^2 vanishes."""
    roots = np.roots([c, b, a]) if c != 0 else np.array([-a / b])
    real = [float(r.real) for r in roots if abs(r.imag) < 1e-12 and -1e-12 <= r.real <= 1 + 1e-12]
    if not real:
        raise ValueError("the thrust-curvature law has no zero-thrust curvature in [0, 1]")
    return min(real)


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
        return (np.clip(np.asarray(stroke_bias, float), -limit, limit),
                np.clip(np.asarray(curvature, float), 0.0, 1.0))

    def still_water_thrust(self, curvature):
        """f_T0(kappa), N per fin (the rebuilt eq. 6)."""
        a, b, c = self.coefficients
        k = np.asarray(curvature, float)
        return a + b * k + c * k * k

    def fin_forces(self, stroke_bias, curvature, U):
        """Per-fin (thrust, lift) in N for the saturated commands; arrays of 4."""
        phi, kappa = self.saturate(stroke_bias, curvature)
        thrust = self.still_water_thrust(kappa) + self.params["thrust_flow_slope"] * U
        lift = self.params["k_lift"] * phi
        return thrust, lift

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
        return np.array([X, 0.0, Z, K, M, N])

    def outputs(self, stroke_bias, curvature, U):
        """Everything the FMU outputs, as a dict of floats (SI)."""
        return self.output_dict(*self.fin_forces(stroke_bias, curvature, U))

    def output_dict(self, thrust, lift):
        """Per-fin thrust and lift and the body forces they make, as a dict of floats."""
        tau = self.body_forces(thrust, lift)
        out = {}
        for i, fin in enumerate(FIN_NAMES):
            out[f"thrust_{fin}"] = float(thrust[i])
            out[f"lift_{fin}"] = float(lift[i])
        out.update({name: float(value) for name, value in zip(("X", "Y", "Z", "K", "M", "N"), tau)})
        return out
