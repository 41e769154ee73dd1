"""The complete hydrodynamic vehicle (variant 6dof_full): the 6-DOF equations of
``model.py`` with the full added-mass Coriolis matrix and the lift that opposes
its Munk moment.

    M nu' + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau + tau_cf + tau_L + tau_fin

* M_A from Lamb's k-factors of the prolate spheroid (Xudot = -k1 m,
  Yvdot = Zwdot = -k2 m, Mqdot = Nrdot = -k' I_w, I_w = m (a^2 + b^2) / 5 of
  the displaced water), C_A complete (munk_factor = 1), so the Munk moment
  M = -(Zwdot - Xudot) u_r w_r (and N = -(Xudot - Yvdot) u_r v_r) acts.
* tau_cf, the hull's viscous cross-flow drag (Allen & Perkins' viscous term)
  by strips of the spheroid, R(x) = (D/2) sqrt(1 - (2x/L)^2), each in the
  local cross flow v_x = v_r + x r, w_x = w_r - x q:
      dY = -1/2 rho Cd_cross 2R |V_x| v_x dx,  dZ = -1/2 rho Cd_cross 2R |V_x| w_x dx,
      |V_x| = sqrt(v_x^2 + w_x^2),  dM = -x dZ,  dN = x dY
  (10 Gauss-Legendre strips on each half of the hull in x = +-(L/2) sin(phi);
  in pure sway, heave, pitch and yaw it is the default vehicle's Yvv, Zww,
  Mqq, Nrr to 2e-13, and this variant sets those to 0).
* tau_L, the hull's viscous (body) lift after Hoerner, as Prestero's REMUS
  model has it: a force at x_hull_lift, linear in the incidence,
      Y = -c |u_r| v_r,  Z = -c |u_r| w_r,  c = 1/2 rho D^2 hull_lift_slope,
      M = -x_L Z,  N = x_L Y,  x_L = sign(u_r) x_hull_lift
  (x_hull_lift < 0: aft of the centre in the direction of travel, mirrored in reverse, so the
  lift's moment opposes the Munk moment for any u v; forces taken about the CG, 1 cm from the
  hull's centre: the Z-lift's roll arm is not modelled, see the model card).
* tau_fin, the pectoral fins' normal force at their centres of pressure
  r_i (lift slope from the planform, Whicker & Fehlner's low-aspect-ratio
  formula with the hull as a reflection plane, AR_e = 2 span / chord):
      a_L = 1.8 pi AR_e / (1.8 + sqrt(AR_e^2 + 4)),  k = 1/2 rho (span chord) a_L |u_r|
      F_i = -k [0, P_yy v_i, P_zz w_i],  [v_i, w_i] = the y, z parts of nu_r + omega x r_i
  with the flapping fin's plane averaged over its stroke theta(t) =
  Phi_amp sin(2 pi f t) about the horizontal: P_yy = <sin^2 theta> =
  (1 - J0(2 Phi_amp)) / 2, P_zz = <cos^2 theta> = (1 + J0(2 Phi_amp)) / 2. The
  free-stream speed is |u_r|, the fins block's U; at hover (u_r = 0) this
  force vanishes and the fins keep their flapping damping Zw, Kp, Mq.

Why the fins' normal force is here and not in the fins block: it depends on
the vehicle's velocity at each fin (v, w, p, q, r), which the fins block does
not receive (its inputs are the commands and U), and inside the vehicle it is
integrated with the state over every RK4 substep instead of being held over a
communication step; the fins block's interface and forces stay as they are.
"""
import math
from pathlib import Path

from ..common import marine
from ..common.parameters import DEFAULT_SET, load_extension
from .model import SPECS as DEFAULT_SPECS
from .model import STILL_WATER, Vehicle

EXTENSION_FILE = Path(__file__).with_name("parameters_6dof_full.json")
SPECS = load_extension(DEFAULT_SPECS, EXTENSION_FILE)
STRIPS_PER_HALF = 10  # Gauss-Legendre points per half: pure-mode integrals to 2e-13


def bessel_j0(x):
    """J0(x) by its power series (terms to 1e-17 for |x| <= 2 pi; math has no J0)."""
    term, total, k = 1.0, 1.0, 0
    while abs(term) > 1e-17 * abs(total) and k < 60:
        k += 1
        term *= -(x / 2) ** 2 / (k * k)
        total += term
    return total


def gauss_legendre(n):
    """(nodes, weights) of the n-point Gauss-Legendre rule on [-1, 1]: each node the root of
    P_n by Newton's method from Tricomi's estimate, its weight 2 / ((1 - x^2) P_n'(x)^2)."""
    nodes, weights = [], []
    for i in range(n):
        x = math.cos(math.pi * (i + 0.75) / (n + 0.5))
        for _ in range(100):
            p_prev, p = 1.0, x  # P_0, P_1, then the three-term recurrence up to P_n
            for k in range(2, n + 1):
                p_prev, p = p, ((2 * k - 1) * x * p - (k - 1) * p_prev) / k
            slope = n * (x * p - p_prev) / (x * x - 1.0)
            dx = p / slope
            x -= dx
            if abs(dx) <= 1e-16:
                break
        nodes.append(x)
        weights.append(2.0 / ((1.0 - x * x) * slope * slope))
    return nodes[::-1], weights[::-1]


def low_aspect_ratio_lift_slope(aspect_ratio):
    """dC_L/dalpha per rad of a low-aspect-ratio surface (Whicker & Fehlner), no sweep."""
    return 1.8 * math.pi * aspect_ratio / (1.8 + math.sqrt(aspect_ratio ** 2 + 4.0))


def stroke_projections(amplitude_deg):
    """(P_yy, P_zz): <sin^2>, <cos^2> of a stroke angle Phi_amp sin(omega t) over a cycle."""
    j0 = bessel_j0(2.0 * math.radians(amplitude_deg))
    return 0.5 * (1.0 - j0), 0.5 * (1.0 + j0)


class FullVehicle(Vehicle):
    """The Gen2 hull with the full C_A, hull cross-flow by strips, hull lift and fin lift;
    the same interface as :class:`Vehicle`."""

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        super().__init__(parameter_set, **overrides)
        p = self.params
        rho = p["rho"]
        half_length = 0.5 * p["L_hull"]
        # strips: x = +-a sin(phi), 2R dx = D a cos^2(phi) dphi on phi in [0, pi/2]
        nodes, weights = gauss_legendre(STRIPS_PER_HALF)
        phi = [0.25 * math.pi * (node + 1.0) for node in nodes]
        width = [0.25 * math.pi * w * p["D_hull"] * half_length * math.cos(angle) ** 2
                 for w, angle in zip(weights, phi)]
        x = [half_length * math.sin(angle) for angle in phi]
        self.strips = [(s * xi, 0.5 * rho * p["Cd_cross"] * wi)
                       for s in (1.0, -1.0) for xi, wi in zip(x, width)]
        self.hull_lift = 0.5 * rho * p["D_hull"] ** 2 * p["hull_lift_slope"]
        self.fin_area = p["fin_span"] * p["fin_chord"]
        self.fin_lift_slope = low_aspect_ratio_lift_slope(2.0 * p["fin_span"] / p["fin_chord"])
        self.fin_lift = 0.5 * rho * self.fin_area * self.fin_lift_slope
        self.P_yy, self.P_zz = stroke_projections(p["fin_stroke_amplitude"])
        self.fin_positions = ((p["x_F"], p["y_L"], p["z_P"]), (p["x_B"], p["y_L"], p["z_P"]),
                              (p["x_F"], p["y_R"], p["z_P"]), (p["x_B"], p["y_R"], p["z_P"]))

    # -- the forces this variant adds -----------------------------------------------
    def cross_flow_forces(self, nu_r):
        """tau_cf: the hull's viscous cross-flow drag by strips, [X Y Z K M N] (N, N m)."""
        _, v, w, _, q, r = nu_r
        Y = Z = M = N = 0.0
        for x, c in self.strips:
            vx, wx = v + x * r, w - x * q
            speed = math.sqrt(vx * vx + wx * wx)
            dY, dZ = -c * speed * vx, -c * speed * wx
            Y += dY
            Z += dZ
            M -= x * dZ
            N += x * dY
        return [0.0, Y, Z, 0.0, M, N]

    def lift_forces(self, nu_r):
        """tau_L + tau_fin: the hull's body lift and the fins' normal force, [X Y Z K M N]."""
        u, v, w, p, q, r = nu_r
        speed = abs(u)
        c = self.hull_lift * speed
        Y, Z = -c * v, -c * w
        # aft of the centre in the direction of travel: the hull is fore-aft symmetric, so in reverse
        # the lift acts as far ahead (a fixed aft x_cp would add to the Munk moment instead)
        x_L = self.params["x_hull_lift"] * math.copysign(1.0, u)
        K, M, N = 0.0, -x_L * Z, x_L * Y
        k = self.fin_lift * speed
        for x, y, z in self.fin_positions:
            v_i = v + r * x - p * z          # (omega x r_i)_y = r x - p z
            w_i = w + p * y - q * x          # (omega x r_i)_z = p y - q x
            Fy, Fz = -k * self.P_yy * v_i, -k * self.P_zz * w_i
            Y += Fy
            Z += Fz
            K += y * Fz - z * Fy             # r_i x F_i with F_x = 0
            M += -x * Fz
            N += x * Fy
        return [0.0, Y, Z, K, M, N]

    def added_forces(self, nu_r):
        return [a + b for a, b in zip(self.cross_flow_forces(nu_r), self.lift_forces(nu_r))]

    # -- the equations with them ------------------------------------------------------
    @staticmethod
    def _relative_velocity(x, current):
        """nu_r from the state (12,) and the current in NED (3,)."""
        _, _, _, phi, theta, psi, u, v, w, p, q, r = x
        cphi, sphi = math.cos(phi), math.sin(phi)
        cth, sth = math.cos(theta), math.sin(theta)
        cpsi, spsi = math.cos(psi), math.sin(psi)
        cN, cE, cD = current
        uc = cpsi * cth * cN + spsi * cth * cE - sth * cD
        vc = ((-spsi * cphi + cpsi * sth * sphi) * cN + (cpsi * cphi + sphi * sth * spsi) * cE
              + cth * sphi * cD)
        wc = ((spsi * sphi + cpsi * cphi * sth) * cN + (-cpsi * sphi + sth * spsi * cphi) * cE
              + cth * cphi * cD)
        return (u - uc, v - vc, w - wc, p, q, r)

    def _rhs(self, x, tau, current):
        derivative = super()._rhs(x, tau, current)
        extra = self.added_forces(self._relative_velocity(x, current))
        for i, value in enumerate(self._M_inv_times(extra)):
            derivative[6 + i] += value
        return derivative

    def accelerations(self, eta, nu, tau, current_ned=STILL_WATER, R=None):
        nu_dot = super().accelerations(eta, nu, tau, current_ned, R)
        nu_r = self._relative_velocity(list(eta) + list(nu), list(current_ned))
        return tuple(a + b for a, b in zip(nu_dot, marine.mat_vec(self.M_inv, self.added_forces(nu_r))))
