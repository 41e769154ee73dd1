"""6-DOF rigid-body vehicle after Fossen (2011), ch. 3-7, as used by the Gen2 paper (eq. 2):

    M nu' + C(nu) nu + D(nu_r) nu_r + g(eta) = tau,     eta' = J(eta) nu

with M = M_RB + M_A, C = C_RB(nu) + C_A(nu_r), nu_r = nu - nu_c the velocity
relative to an earth-fixed, constant water current. The linear-velocity blocks
of C_A (Munk moment, added-mass Coriolis forces) are scaled by munk_factor
(default 0, argued in docs/model.md); C_A stays skew-symmetric for any factor. The pure numpy model; the
FMU slave in ``slave.py`` only exposes it. Body axes x forward, y starboard,
z down; NED earth axes; SI units throughout.
"""
import math
from pathlib import Path

import numpy as np

from ..common import marine
from ..common.parameters import load_specs, resolve

PARAMETER_FILE = Path(__file__).with_name("parameters.json")
SPECS = load_specs(PARAMETER_FILE)

STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
FORCE_NAMES = ("X", "Y", "Z", "K", "M", "N")


class Vehicle:
    """The Gen2 (or Gen1) hull as a 6-DOF Fossen model.

    Parameters are named as in Fossen's textbook (m, Ix, Xudot, Zww, ...) and
    documented with unit and source in ``parameters.json``; pass overrides as
    keywords, e.g. ``Vehicle(m=16.0)``, or pick a set with ``parameter_set``.
    Raises ValueError naming the parameter and value when one is out of range.
    """

    def __init__(self, parameter_set="gen2", **overrides):
        self.params = resolve(SPECS, overrides, parameter_set)
        p = self.params
        self.r_g = np.array([p["xg"], p["yg"], p["zg"]])
        self.r_b = np.array([p["xb"], p["yb"], p["zb"]])
        self.W = p["m"] * p["g"]
        self.B = p["rho"] * p["g"] * p["volume"]
        inertia_cg = np.diag([p["Ix"], p["Iy"], p["Iz"]])
        S = marine.skew(self.r_g)
        inertia_origin = inertia_cg - p["m"] * S @ S  # parallel-axis theorem, Fossen eq. 3.37
        self.M_RB = marine.rigid_body_mass_matrix(p["m"], inertia_origin, self.r_g)
        self.M_A = -np.diag([p["Xudot"], p["Yvdot"], p["Zwdot"],
                             p["Kpdot"], p["Mqdot"], p["Nrdot"]])
        self.M = self.M_RB + self.M_A
        self.M_inv = np.linalg.inv(self.M)
        self.D_linear = -np.array([p["Xu"], p["Yv"], p["Zw"], p["Kp"], p["Mq"], p["Nr"]])
        self.D_quadratic = -np.array([p["Xuu"], p["Yvv"], p["Zww"],
                                      p["Kpp"], p["Mqq"], p["Nrr"]])
        self.munk_factor = p["munk_factor"]
        self.h_max = p["h_max"]
        self.eta = np.array([p[n + "0"] for n in STATE_NAMES[:6]], dtype=float)
        self.nu = np.array([p[n + "0"] for n in STATE_NAMES[6:]], dtype=float)

    # -- equations ---------------------------------------------------------
    def current_in_body(self, eta, current_ned):
        """Linear current velocity [u_c v_c w_c] in body axes, m/s."""
        R = marine.rotation_body_to_ned(eta[3], eta[4], eta[5])
        return R.T @ current_ned

    def added_mass_coriolis(self, nu_r):
        """C_A(nu_r) with its linear-velocity blocks scaled by munk_factor (skew-symmetric for any factor)."""
        C_A = marine.coriolis_from_mass_matrix(self.M_A, nu_r)
        C_A[:3, 3:] *= self.munk_factor
        C_A[3:, :3] *= self.munk_factor
        return C_A

    def damping(self, nu_r):
        """D(nu_r) nu_r: linear plus diagonal quadratic damping force, N and N m."""
        return (self.D_linear + self.D_quadratic * np.abs(nu_r)) * nu_r

    def accelerations(self, eta, nu, tau, current_ned=np.zeros(3), R=None):
        """nu' for generalized force tau (6,) and an earth-fixed current (3,), SI.

        ``R`` is R_b^n(eta) if the caller has it already (it is only needed with a current).
        """
        forces = (tau
                  - marine.coriolis_force(self.M_RB, nu)
                  - marine.restoring_forces(eta, self.W, self.B, self.r_g, self.r_b))
        if current_ned.any():
            R = marine.rotation_body_to_ned(eta[3], eta[4], eta[5]) if R is None else R
            v_c = R.T @ current_ned
            nu_r = nu - np.concatenate([v_c, np.zeros(3)])
            # d/dt of the body-axis current for a current constant in NED: -omega x v_c
            forces = forces + self.M_A @ np.concatenate([-marine.cross(nu[3:], v_c), np.zeros(3)])
        else:
            nu_r = nu
        forces = forces - marine.coriolis_force(self.M_A, nu_r, self.munk_factor) - self.damping(nu_r)
        return self.M_inv @ forces

    def kinematics(self, eta, nu, R=None):
        """eta' = J(eta) nu (Fossen eq. 2.40); GimbalLockError near theta = +-90 deg."""
        R = marine.rotation_body_to_ned(eta[3], eta[4], eta[5]) if R is None else R
        T = marine.euler_rate_matrix(eta[3], eta[4])
        return np.concatenate([R @ nu[:3], T @ nu[3:]])

    def derivatives(self, state, tau, current_ned):
        """Time derivative of state = [eta, nu] (12,)."""
        eta, nu = state[:6], state[6:]
        R = marine.rotation_body_to_ned(eta[3], eta[4], eta[5])
        return np.concatenate([self.kinematics(eta, nu, R),
                               self.accelerations(eta, nu, tau, current_ned, R)])

    # -- integration -------------------------------------------------------
    def step(self, dt, tau, current_ned=np.zeros(3)):
        """Advance the state by dt (s) with tau and the current held constant.

        Classic RK4 on substeps no longer than h_max: the dynamics are smooth
        and non-stiff (fastest mode is roll, period ~1 s), so a fixed-step
        4th-order method is accurate to ~1e-9 here and its cost is fixed,
        independent of the master's communication step.
        """
        tau = np.asarray(tau, dtype=float)
        current_ned = np.asarray(current_ned, dtype=float)
        n = max(1, math.ceil(dt / self.h_max - 1e-9))
        h = dt / n
        x = np.concatenate([self.eta, self.nu])
        for _ in range(n):
            k1 = self.derivatives(x, tau, current_ned)
            k2 = self.derivatives(x + 0.5 * h * k1, tau, current_ned)
            k3 = self.derivatives(x + 0.5 * h * k2, tau, current_ned)
            k4 = self.derivatives(x + h * k3, tau, current_ned)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        marine.euler_rate_matrix(x[3], x[4])  # refuse to report a state past the singularity
        self.eta, self.nu = x[:6], x[6:]

    # -- outputs -----------------------------------------------------------
    def kinetic_energy(self):
        """0.5 nu^T M nu, J (rigid body plus added mass)."""
        return 0.5 * self.nu @ self.M @ self.nu

    def outputs(self, tau, current_ned=np.zeros(3)):
        """Everything the FMU outputs, as a dict of floats (SI)."""
        nu_dot = self.accelerations(self.eta, self.nu, np.asarray(tau, float),
                                    np.asarray(current_ned, float))
        # inertial acceleration of the body origin in body axes (what an IMU there feels, plus gravity)
        a_body = nu_dot[:3] + marine.cross(self.nu[3:], self.nu[:3])
        specific_force = a_body - marine.gravity_in_body(self.eta[3], self.eta[4], self.params["g"])
        v_c = self.current_in_body(self.eta, np.asarray(current_ned, float))
        out = dict(zip(STATE_NAMES, np.concatenate([self.eta, self.nu])))
        out.update({n + "dot": value for n, value in zip(STATE_NAMES[6:], nu_dot)})
        out.update(ax=a_body[0], ay=a_body[1], az=a_body[2],
                   fx=specific_force[0], fy=specific_force[1], fz=specific_force[2],
                   depth=self.eta[2], u_r=self.nu[0] - v_c[0])
        return {k: float(v) for k, v in out.items()}
