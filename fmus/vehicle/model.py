"""6-DOF rigid-body vehicle after Fossen (2011), ch. 3-7, as used by the Gen2 paper (eq. 2):

    M nu' + C(nu) nu + D(nu_r) nu_r + g(eta) = tau,     eta' = J(eta) nu

with M = M_RB + M_A, C = C_RB(nu) + C_A(nu_r), nu_r = nu - nu_c the velocity
relative to an earth-fixed, constant water current. The linear-velocity blocks
of C_A (Munk moment, added-mass Coriolis forces) are scaled by munk_factor
(default 0, argued in docs/model.md); C_A stays skew-symmetric for any factor. The model
runs on the standard library only (floats, tuples, ``math``); the FMU slave in ``slave.py``
only exposes it. Body axes x forward, y starboard, z down; NED earth axes; SI units throughout.
"""
import math
import operator
from pathlib import Path

from ..common import marine
from ..common.parameters import DEFAULT_SET, load_specs, resolve

PARAMETER_FILE = Path(__file__).with_name("parameters.json")
SPECS = load_specs(PARAMETER_FILE)

STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
FORCE_NAMES = ("X", "Y", "Z", "K", "M", "N")
STILL_WATER = (0.0, 0.0, 0.0)


def _diagonal(matrix):
    """The diagonal of a diagonal matrix, as floats; None if an entry off it is not zero."""
    if all(value == 0.0 for i, row in enumerate(matrix) for j, value in enumerate(row) if i != j):
        return tuple(float(row[i]) for i, row in enumerate(matrix))
    return None


def _product(matrix):
    """v -> matrix @ v on plain floats, as a function: entrywise for a diagonal matrix (the
    paper's M_RB and M, whose origin is the CG), over each row's non-zero entries otherwise."""
    diagonal = _diagonal(matrix)
    if diagonal is not None:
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
        self.r_g = (p["xg"], p["yg"], p["zg"])
        self.r_b = (p["xb"], p["yb"], p["zb"])
        self.W = p["m"] * p["g"]
        self.B = p["rho"] * p["g"] * p["volume"]
        inertia_cg = marine.diagonal((p["Ix"], p["Iy"], p["Iz"]))
        S = marine.skew(self.r_g)
        mS = tuple(tuple(p["m"] * x for x in row) for row in S)
        inertia_origin = marine.mat_add(inertia_cg, marine.mat_mul(mS, S), -1.0)  # parallel axes, Fossen eq. 3.37
        self.M_RB = marine.rigid_body_mass_matrix(p["m"], inertia_origin, self.r_g)
        self.M_A = marine.diagonal([-p[n] for n in ("Xudot", "Yvdot", "Zwdot", "Kpdot", "Mqdot", "Nrdot")])
        self.M = marine.mat_add(self.M_RB, self.M_A)
        self.M_inv = marine.inverse(self.M)
        self.D_linear = tuple(-p[n] for n in ("Xu", "Yv", "Zw", "Kp", "Mq", "Nr"))
        self.D_quadratic = tuple(-p[n] for n in ("Xuu", "Yvv", "Zww", "Kpp", "Mqq", "Nrr"))
        self.munk_factor = p["munk_factor"]
        self.h_max = p["h_max"]
        # the matrices as functions on plain floats for the scalar right-hand side used by step()
        self._M_RB_times = _product(self.M_RB)
        self._M_A = [self.M_A[i][i] for i in range(6)]
        self._M_inv_times = _product(self.M_inv)
        # _rhs applies diagonal ones entrywise itself, as _product does, without a call
        self._M_RB_diagonal, self._M_inv_diagonal = _diagonal(self.M_RB), _diagonal(self.M_inv)
        self._D_linear = list(self.D_linear)
        self._D_quadratic = list(self.D_quadratic)
        # the restoring forces' weight and moment arms
        W, B = self.W, self.B
        (xg, yg, zg), (xb, yb, zb) = self.r_g, self.r_b
        self._restoring = (W - B, yg * W - yb * B, zg * W - zb * B, xg * W - xb * B)
        # the state, as lists of floats (any sequence of 6 may be assigned)
        self.eta = [float(p[n + "0"]) for n in STATE_NAMES[:6]]
        self.nu = [float(p[n + "0"]) for n in STATE_NAMES[6:]]

    # -- equations ---------------------------------------------------------
    def damping(self, nu_r):
        """D(nu_r) nu_r: linear plus diagonal quadratic damping force, N and N m."""
        return tuple((dl + dq * abs(n)) * n for dl, dq, n in zip(self.D_linear, self.D_quadratic, nu_r))

    def accelerations(self, eta, nu, tau, current_ned=STILL_WATER, R=None):
        """nu' for generalized force tau (6,) and an earth-fixed current (3,), SI: the
        matrix form of the equations (``_rhs`` is the same written out, for speed).

        ``R`` is R_b^n(eta) if the caller has it already (it is only needed with a current).
        """
        nu = tuple(float(x) for x in nu)
        forces = [t - c - g for t, c, g in zip(tau, marine.coriolis_force(self.M_RB, nu),
                                                marine.restoring_forces(eta, self.W, self.B, self.r_g, self.r_b))]
        if any(current_ned):
            R = marine.rotation_body_to_ned(eta[3], eta[4], eta[5]) if R is None else R
            v_c = marine.mat_vec(marine.transpose(R), current_ned)
            nu_r = tuple(a - b for a, b in zip(nu, v_c + STILL_WATER))
            # d/dt of the body-axis current for a current constant in NED: -omega x v_c
            current_rate = marine.mat_vec(self.M_A, tuple(-x for x in marine.cross(nu[3:], v_c)) + STILL_WATER)
            forces = [f + c for f, c in zip(forces, current_rate)]
        else:
            nu_r = nu
        forces = [f - c - d for f, c, d in zip(forces, marine.coriolis_force(self.M_A, nu_r, self.munk_factor),
                                                self.damping(nu_r))]
        return marine.mat_vec(self.M_inv, forces)

    def kinematics(self, eta, nu, R=None):
        """eta' = J(eta) nu (Fossen eq. 2.40); GimbalLockError near theta = +-90 deg."""
        R = marine.rotation_body_to_ned(eta[3], eta[4], eta[5]) if R is None else R
        T = marine.euler_rate_matrix(eta[3], eta[4])
        return marine.mat_vec(R, nu[:3]) + marine.mat_vec(T, nu[3:])

    def derivatives(self, state, tau, current_ned):
        """Time derivative of state = [eta, nu] (12,)."""
        eta, nu = state[:6], state[6:]
        R = marine.rotation_body_to_ned(eta[3], eta[4], eta[5])
        return self.kinematics(eta, nu, R) + self.accelerations(eta, nu, tau, current_ned, R)

    def _rhs(self, x, tau, current):
        """derivatives() on plain floats: the same equations, written out scalar by
        scalar, which is several times faster than the generic matrix products
        (tests/test_vehicle_physics.py checks both agree)."""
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
        derivative = [R00 * u + R01 * v + R02 * w, R10 * u + R11 * v + R12 * w, R20 * u + R21 * v + R22 * w,
                      p + sphi * tth * q + cphi * tth * r, cphi * q - sphi * r, (sphi * q + cphi * r) / cth]
        A0, A1, A2, A3, A4, A5 = self._M_A
        # the relative velocity (uniform current, constant in NED) and M_A nu_c_dot, nu_c_dot = [-omega x v_c, 0]
        cN, cE, cD = current
        if cN or cE or cD:
            uc = R00 * cN + R10 * cE + R20 * cD
            vc = R01 * cN + R11 * cE + R21 * cD
            wc = R02 * cN + R12 * cE + R22 * cD
            ur, vr, wr = u - uc, v - vc, w - wc
            rate0, rate1, rate2 = A0 * -(q * wc - r * vc), A1 * -(r * uc - p * wc), A2 * -(p * vc - q * uc)
        else:  # still water
            ur, vr, wr = u, v, w
            rate0 = rate1 = rate2 = 0.0
        M_RB = self._M_RB_diagonal
        if M_RB is None:
            a0, a1, a2, b0, b1, b2 = self._M_RB_times((u, v, w, p, q, r))
        else:
            a0, a1, a2, b0, b1, b2 = M_RB[0] * u, M_RB[1] * v, M_RB[2] * w, M_RB[3] * p, M_RB[4] * q, M_RB[5] * r
        # C_RB(nu) nu = [omega x a, v x a + omega x b], plus C_A(nu_r) nu_r's angular-velocity block
        f0, f1, f2 = q * a2 - r * a1, r * a0 - p * a2, p * a1 - q * a0
        f3 = v * a2 - w * a1 + q * b2 - r * b1
        f4 = w * a0 - u * a2 + r * b0 - p * b2
        f5 = u * a1 - v * a0 + p * b1 - q * b0
        ba0, ba1, ba2 = A3 * p, A4 * q, A5 * r
        k = self.munk_factor
        if k:  # C_A's linear-velocity blocks, scaled by munk_factor
            aa0, aa1, aa2 = A0 * ur, A1 * vr, A2 * wr
            f0 += k * (q * aa2 - r * aa1)
            f1 += k * (r * aa0 - p * aa2)
            f2 += k * (p * aa1 - q * aa0)
            f3 += k * (vr * aa2 - wr * aa1) + q * ba2 - r * ba1
            f4 += k * (wr * aa0 - ur * aa2) + r * ba0 - p * ba2
            f5 += k * (ur * aa1 - vr * aa0) + p * ba1 - q * ba0
        else:  # the default's munk_factor = 0 scales the linear-velocity terms out
            f3 += q * ba2 - r * ba1
            f4 += r * ba0 - p * ba2
            f5 += p * ba1 - q * ba0
        DL0, DL1, DL2, DL3, DL4, DL5 = self._D_linear
        DQ0, DQ1, DQ2, DQ3, DQ4, DQ5 = self._D_quadratic
        net, gy, gz, gx = self._restoring  # W - B, yg W - yb B, zg W - zb B, xg W - xb B
        t0, t1, t2, t3, t4, t5 = tau
        # tau - C nu - D(nu_r) nu_r - g(eta) + M_A nu_c_dot
        e0 = t0 - f0 - (DL0 + DQ0 * abs(ur)) * ur - net * sth + rate0
        e1 = t1 - f1 - (DL1 + DQ1 * abs(vr)) * vr - -net * cth * sphi + rate1
        e2 = t2 - f2 - (DL2 + DQ2 * abs(wr)) * wr - -net * cth * cphi + rate2
        e3 = t3 - f3 - (DL3 + DQ3 * abs(p)) * p - (-gy * cth * cphi + gz * cth * sphi)
        e4 = t4 - f4 - (DL4 + DQ4 * abs(q)) * q - (gz * sth + gx * cth * cphi)
        e5 = t5 - f5 - (DL5 + DQ5 * abs(r)) * r - (-gx * cth * sphi - gy * sth)
        M_inv = self._M_inv_diagonal
        if M_inv is None:
            derivative += self._M_inv_times((e0, e1, e2, e3, e4, e5))
        else:
            derivative += (M_inv[0] * e0, M_inv[1] * e1, M_inv[2] * e2, M_inv[3] * e3, M_inv[4] * e4, M_inv[5] * e5)
        return derivative

    # -- integration -------------------------------------------------------
    def step(self, dt, tau, current_ned=STILL_WATER, t=0.0):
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
        x = [float(value) for value in (*self.eta, *self.nu)]  # numpy scalars set from outside would be slow
        rhs, cos = self._rhs, math.cos
        half, sixth = 0.5 * h, h / 6.0  # as the products 0.5 * h * k and (h / 6.0) * (...) round them
        for i in range(n):
            try:
                k1 = rhs(x, tau, current)
                k2 = rhs([xi + half * ki for xi, ki in zip(x, k1)], tau, current)
                k3 = rhs([xi + half * ki for xi, ki in zip(x, k2)], tau, current)
                k4 = rhs([xi + h * ki for xi, ki in zip(x, k3)], tau, current)
                new = [xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
                cos_theta = cos(new[4])
                if cos_theta * cos(x[4]) <= 0.0 or abs(cos_theta) < marine.GIMBAL_LOCK_COS:
                    raise marine.GimbalLockError(
                        f"pitch theta reaches +-90 deg ({math.degrees(x[4]):.2f} -> {math.degrees(new[4]):.2f} deg): "
                        "the Euler-angle kinematics eta' = J(eta) nu are singular there")
            except marine.GimbalLockError as error:
                names = ("x_n", "y_e", "z_d", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
                state = ", ".join(f"{name} = {value:.6g}" for name, value in zip(names, x))
                raise marine.GimbalLockError(f"{error}, in the RK4 substep from t = {t + i * h:.6g} s to "
                                             f"{t + (i + 1) * h:.6g} s; state at its start: {state}") from None
            x = new
        self.eta, self.nu = x[:6], x[6:]

    # -- outputs -----------------------------------------------------------
    def kinetic_energy(self):
        """0.5 nu^T M nu, J (rigid body plus added mass)."""
        return 0.5 * sum(n * m for n, m in zip(self.nu, marine.mat_vec(self.M, self.nu)))

    def outputs(self, tau, current_ned=STILL_WATER):
        """Everything the FMU outputs, as a dict of floats (SI)."""
        state = [float(value) for value in (*self.eta, *self.nu)]
        current = [float(c) for c in current_ned]
        nu_dot = self._rhs(state, [float(f) for f in tau], current)[6:]
        x, y, z, phi, theta, psi, u, v, w, p, q, r = state
        # inertial acceleration of the body origin in body axes: v' + omega x v
        a_body = (nu_dot[0] + q * w - r * v, nu_dot[1] + r * u - p * w, nu_dot[2] + p * v - q * u)
        # specific force (what an accelerometer there measures): a - R^T [0 0 g]
        g_body = marine.gravity_in_body(phi, theta, self.params["g"])
        cth, sth, cpsi, spsi = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
        u_current = cpsi * cth * current[0] + spsi * cth * current[1] - sth * current[2]  # (R^T v_c)_x
        out = dict(zip(STATE_NAMES, state))
        out.update(zip(("udot", "vdot", "wdot", "pdot", "qdot", "rdot"), nu_dot))
        out.update(ax=a_body[0], ay=a_body[1], az=a_body[2],
                   fx=a_body[0] - g_body[0], fy=a_body[1] - g_body[1], fz=a_body[2] - g_body[2],
                   depth=z, u_r=u - u_current)
        return out
