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
import operator
from pathlib import Path

import numpy as np

import fmus
from fmus.common.parameters import DEFAULT_SET, load_specs, resolve

from ..common import marine

BLOCKS_DIR = Path(fmus.__file__).resolve().parent  # the live parameter files

PARAMETER_FILE = BLOCKS_DIR / "vehicle" / "parameters.json"
SPECS = load_specs(PARAMETER_FILE)

STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
FORCE_NAMES = ("X", "Y", "Z", "K", "M", "N")


def _product(matrix):
    """v -> matrix @ v on plain floats, as a function: entrywise for a diagonal matrix (the
    paper's M_RB and M, whose origin is the CG), over each row's non-zero entries otherwise."""
    matrix = np.asarray(matrix, dtype=float)
    if not np.count_nonzero(matrix - np.diag(np.diag(matrix))):
        diagonal = np.diag(matrix).tolist()
        return lambda v: list(map(operator.mul, diagonal, v))
    rows = [[(j, float(value)) for j, value in enumerate(row) if value != 0.0] for row in matrix]
    return lambda v: [sum(m * v[j] for j, m in row) for row in rows]


class Vehicle:
    """The Gen2 (or Gen1) hull as a 6-DOF Fossen model.

    Parameters are named as in Fossen's textbook (m, Ix, Xudot, Zww, ...) and
    documented with unit and source in ``parameters.json``; pass overrides as
    keywords, e.g. ``Vehicle(m=16.0)``, or pick a set with ``parameter_set``.
    Raises ValueError naming the parameter and value when one is out of range.
    """

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        self.params = resolve(self.specs, overrides, parameter_set)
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
        # the same matrices on plain floats for the scalar right-hand side used by step()
        self._M_RB_times = _product(self.M_RB)
        self._M_A = np.diag(self.M_A).tolist()
        self._M_inv_times = _product(self.M_inv)
        self._D_linear = self.D_linear.tolist()
        self._D_quadratic = self.D_quadratic.tolist()
        # the restoring forces' weight and moment arms, as plain floats (numpy scalars are slow)
        W, B = self.W, self.B
        (xg, yg, zg), (xb, yb, zb) = self.r_g.tolist(), self.r_b.tolist()
        self._restoring = (W - B, yg * W - yb * B, zg * W - zb * B, xg * W - xb * B)
        self.eta = np.array([p[n + "0"] for n in STATE_NAMES[:6]], dtype=float)
        self.nu = np.array([p[n + "0"] for n in STATE_NAMES[6:]], dtype=float)

    # -- equations ---------------------------------------------------------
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

    def _rhs(self, x, tau, current):
        """derivatives() on plain floats: the same equations, written out scalar by
        scalar because numpy's per-call overhead dominates on 3- and 6-vectors
        (about 4x faster; tests/test_vehicle_physics.py checks both agree)."""
        px, py, pz, phi, theta, psi, u, v, w, p, q, r = x
        cphi, sphi = math.cos(phi), math.sin(phi)
        cth, sth = math.cos(theta), math.sin(theta)
        cpsi, spsi = math.cos(psi), math.sin(psi)
        if abs(cth) < marine.GIMBAL_LOCK_COS:
            marine.euler_rate_matrix(phi, theta)  # raises GimbalLockError with the message
        R00, R01, R02 = cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth
        R10, R11, R12 = spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi
        R20, R21, R22 = -sth, cth * sphi, cth * cphi
        tth = sth / cth
        eta_dot = [R00 * u + R01 * v + R02 * w, R10 * u + R11 * v + R12 * w, R20 * u + R21 * v + R22 * w,
                   p + sphi * tth * q + cphi * tth * r, cphi * q - sphi * r, (sphi * q + cphi * r) / cth]
        # relative velocity and the current's body-axis rate (uniform current, constant in NED)
        cN, cE, cD = current
        if cN or cE or cD:
            uc = R00 * cN + R10 * cE + R20 * cD
            vc = R01 * cN + R11 * cE + R21 * cD
            wc = R02 * cN + R12 * cE + R22 * cD
        else:  # still water
            uc = vc = wc = 0.0
        ur, vr, wr = u - uc, v - vc, w - wc
        nu = (u, v, w, p, q, r)
        momentum = self._M_RB_times(nu)
        a, b = momentum[:3], momentum[3:]
        # C_RB(nu) nu = [omega x a, v x a + omega x b]
        f = [q * a[2] - r * a[1], r * a[0] - p * a[2], p * a[1] - q * a[0],
             v * a[2] - w * a[1] + q * b[2] - r * b[1],
             w * a[0] - u * a[2] + r * b[0] - p * b[2],
             u * a[1] - v * a[0] + p * b[1] - q * b[0]]
        A = self._M_A
        k = self.munk_factor
        ba = (A[3] * p, A[4] * q, A[5] * r)
        if k:
            aa = (A[0] * ur, A[1] * vr, A[2] * wr)
            f[0] += k * (q * aa[2] - r * aa[1])
            f[1] += k * (r * aa[0] - p * aa[2])
            f[2] += k * (p * aa[1] - q * aa[0])
            f[3] += k * (vr * aa[2] - wr * aa[1]) + q * ba[2] - r * ba[1]
            f[4] += k * (wr * aa[0] - ur * aa[2]) + r * ba[0] - p * ba[2]
            f[5] += k * (ur * aa[1] - vr * aa[0]) + p * ba[1] - q * ba[0]
        else:  # the default's munk_factor = 0 scales the linear-velocity terms out
            f[3] += q * ba[2] - r * ba[1]
            f[4] += r * ba[0] - p * ba[2]
            f[5] += p * ba[1] - q * ba[0]
        nu_r = (ur, vr, wr, p, q, r)
        DL, DQ = self._D_linear, self._D_quadratic
        net, gy, gz, gx = self._restoring  # W - B, yg W - yb B, zg W - zb B, xg W - xb B
        g = (net * sth, -net * cth * sphi, -net * cth * cphi,
             -gy * cth * cphi + gz * cth * sphi,
             gz * sth + gx * cth * cphi,
             -gx * cth * sphi - gy * sth)
        # M_A nu_c_dot with nu_c_dot = [-omega x v_c, 0]
        current_rate = (A[0] * -(q * wc - r * vc), A[1] * -(r * uc - p * wc), A[2] * -(p * vc - q * uc))
        forces = [t - fi - (dl + dq * abs(n)) * n - gi for t, fi, dl, dq, n, gi in zip(tau, f, DL, DQ, nu_r, g)]
        forces[0] += current_rate[0]
        forces[1] += current_rate[1]
        forces[2] += current_rate[2]
        return eta_dot + self._M_inv_times(forces)

    # -- integration -------------------------------------------------------
    def step(self, dt, tau, current_ned=np.zeros(3), t=0.0):
        """Advance the state by dt (s) with tau and the current held constant;
        t (s) is the step's start time, for messages only.

        Classic RK4 on substeps no longer than h_max: the dynamics are smooth
        and non-stiff (fastest mode is roll, period ~1 s), so a fixed-step
        4th-order method is accurate to ~1e-9 here and its cost is fixed,
        independent of the master's communication step.

        Raises GimbalLockError, with the substep's time and the state before it,
        when the pitch reaches +-90 deg: a substep can jump over the narrow band
        where cos(theta) is near 0, so a change of its sign counts too; the
        state is left as it was at the start of the step.
        """
        tau = [float(value) for value in tau]
        current = [float(value) for value in current_ned]
        n = max(1, math.ceil(dt / self.h_max - 1e-9))
        h = dt / n
        x = self.eta.tolist() + self.nu.tolist()
        rhs = self._rhs
        for i in range(n):
            try:
                k1 = rhs(x, tau, current)
                k2 = rhs([xi + 0.5 * h * ki for xi, ki in zip(x, k1)], tau, current)
                k3 = rhs([xi + 0.5 * h * ki for xi, ki in zip(x, k2)], tau, current)
                k4 = rhs([xi + h * ki for xi, ki in zip(x, k3)], tau, current)
                new = [xi + (h / 6.0) * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
                if math.cos(new[4]) * math.cos(x[4]) <= 0.0 or abs(math.cos(new[4])) < marine.GIMBAL_LOCK_COS:
                    raise marine.GimbalLockError(
                        f"pitch theta reaches +-90 deg ({math.degrees(x[4]):.2f} -> {math.degrees(new[4]):.2f} deg): "
                        "the Euler-angle kinematics eta' = J(eta) nu are singular there")
            except marine.GimbalLockError as error:
                names = ("x_n", "y_e", "z_d", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
                state = ", ".join(f"{name} = {value:.6g}" for name, value in zip(names, x))
                raise marine.GimbalLockError(f"{error}, in the RK4 substep from t = {t + i * h:.6g} s to "
                                             f"{t + (i + 1) * h:.6g} s; state at its start: {state}") from None
            x = new
        x = np.array(x)
        self.eta, self.nu = x[:6], x[6:]

    # -- outputs -----------------------------------------------------------
    def kinetic_energy(self):
        """0.5 nu^T M nu, J (rigid body plus added mass)."""
        return 0.5 * self.nu @ self.M @ self.nu

    def outputs(self, tau, current_ned=np.zeros(3)):
        """Everything the FMU outputs, as a dict of floats (SI)."""
        state = self.eta.tolist() + self.nu.tolist()
        current = [float(c) for c in current_ned]
        nu_dot = self._rhs(state, [float(f) for f in tau], current)[6:]
        x, y, z, phi, theta, psi, u, v, w, p, q, r = state
        # inertial acceleration of the body origin in body axes: v' + omega x v
        a_body = (nu_dot[0] + q * w - r * v, nu_dot[1] + r * u - p * w, nu_dot[2] + p * v - q * u)
        # specific force (what an accelerometer there measures): a - R^T [0 0 g]
        g_body = marine.gravity_in_body(phi, theta, self.params["g"]).tolist()
        cth, sth, cpsi, spsi = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
        u_current = cpsi * cth * current[0] + spsi * cth * current[1] - sth * current[2]  # (R^T v_c)_x
        out = dict(zip(STATE_NAMES, state))
        out.update(zip(("udot", "vdot", "wdot", "pdot", "qdot", "rdot"), nu_dot))
        out.update(ax=a_body[0], ay=a_body[1], az=a_body[2],
                   fx=a_body[0] - g_body[0], fy=a_body[1] - g_body[1], fz=a_body[2] - g_body[2],
                   depth=z, u_r=u - u_current)
        return out
