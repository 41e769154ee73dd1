"""Physics tests of the 6-DOF vehicle model (fmus.vehicle.model.Vehicle).

Every expected value here comes from physics worked out by hand (energy
balance, closed-form steady states, symmetry, Galilean invariance, linear
theory), never from a snapshot of the model's own output. Tolerances are
written out at each assertion, python-control style.
"""
import math
import re

import numpy as np
import pytest

from fmus.common import marine
from fmus.fins.model import QuasiSteadyFins
from fmus.vehicle.model import SPECS, STATE_NAMES, Vehicle

DEG = math.pi / 180.0
GEN2 = Vehicle().params

# x-z plane mirror of a state [eta, nu] and of a force [X Y Z K M N]:
# y, phi, psi, v, p, r change sign; x, z, theta, u, w, q do not.
STATE_MIRROR = np.array([1, -1, 1, -1, 1, -1, 1, -1, 1, -1, 1, -1], dtype=float)
FORCE_MIRROR = np.array([1, -1, 1, -1, 1, -1], dtype=float)

NO_DAMPING = {name: 0.0 for name in ("Xu", "Yv", "Zw", "Kp", "Mq", "Nr",
                                     "Xuu", "Yvv", "Zww", "Kpp", "Mqq", "Nrr")}
# W = B to the last bit: the Gen2 file's volume is rounded to 12 digits (see test 1).
# rho = 1 makes B = (rho g) volume = g m bit for bit equal to W = m g (rho enters only B)
EXACTLY_NEUTRAL = {"rho": 1.0, "volume": GEN2["m"]}
GENERIC_NU = np.array([0.3, -0.2, 0.1, 0.4, -0.3, 0.5])
# the energy and Galilean-invariance tests also run with the full added-mass Coriolis
# matrix when the model has a factor scaling it
C_A_CASES = [{}] + ([{"munk_factor": 1.0}] if "munk_factor" in SPECS else [])


def initial(nu=None, eta=None):
    """Keyword overrides setting the initial state."""
    values = {}
    if eta is not None:
        values.update({n + "0": float(x) for n, x in zip(STATE_NAMES[:6], eta)})
    if nu is not None:
        values.update({n + "0": float(x) for n, x in zip(STATE_NAMES[6:], nu)})
    return values


def state(vehicle):
    return np.concatenate([vehicle.eta, vehicle.nu])


def simulate(vehicle, tau, duration, dt, current=(0.0, 0.0, 0.0)):
    """States (n+1, 12) at t = 0, dt, ..., duration under constant tau and current."""
    steps = int(round(duration / dt))
    states = [state(vehicle)]
    for _ in range(steps):
        vehicle.step(dt, tau, current)
        states.append(state(vehicle))
    return np.array(states)


# -- 1. equilibrium ----------------------------------------------------------------
def test_gen2_is_neutrally_buoyant_with_cb_above_cg():
    v = Vehicle()
    # W = B up to the rounding of rho g (m / rho)
    assert abs(v.W - v.B) <= 1e-10 * v.W
    assert v.r_b[2] < v.r_g[2]          # CB above CG (z down)
    assert np.allclose(v.r_b[:2], v.r_g[:2], rtol=0, atol=0)


def test_exactly_neutral_vehicle_at_rest_stays_at_rest():
    v = Vehicle(h_max=0.05, **EXACTLY_NEUTRAL)
    assert v.W == v.B
    states = simulate(v, np.zeros(6), 20.0, 1.0)
    assert np.max(np.abs(states)) <= 1e-12


def test_gen2_default_at_rest_drifts_only_by_its_rounding_imbalance():
    """The default file has |B - W| of a few 1e-15 N (volume = m / rho in floating point).

    Every state but heave stays exactly at rest; heave creeps at no more than the
    terminal speed of that imbalance against the linear heave damping.
    """
    v = Vehicle(h_max=0.05)
    duration = 20.0
    states = simulate(v, np.zeros(6), duration, 1.0)
    others = np.delete(states, [2, 8], axis=1)
    assert np.max(np.abs(others)) <= 1e-12
    w_terminal = abs(v.W - v.B) / -GEN2["Zw"]
    assert np.max(np.abs(states[:, 8])) <= 1.0001 * w_terminal
    assert np.max(np.abs(states[:, 2])) <= 1.0001 * w_terminal * duration
    assert np.max(np.abs(states[:, 2])) <= 1e-9


# -- 2. Coriolis does no work; kinetic energy is conserved without damping ---------
def fossen_rigid_body_coriolis_force(m, I_o, r_g, nu):
    """C_RB(nu) nu in Fossen's (2011) eq. 3.60 form:
    [m S(w) v - m S(w) S(r_g) w ; m S(r_g) S(w) v - S(I_o w) w]."""
    def S(a):
        return np.array(marine.skew(a))
    lin, ang = nu[:3], nu[3:]
    return np.concatenate([m * S(ang) @ lin - m * S(ang) @ S(r_g) @ ang,
                           m * S(r_g) @ S(ang) @ lin - S(I_o @ ang) @ ang])


def fossen_added_mass_coriolis(p, nu, linear_blocks=1.0):
    """C_A(nu) for diagonal M_A, written out as in Fossen (2011) eq. 6.43; the blocks C12 and
    C21 (those with u, v, w: Munk moment, added-mass Coriolis forces) times ``linear_blocks``."""
    Xu, Yv, Zw, Kp, Mq, Nr = (p[n] for n in ("Xudot", "Yvdot", "Zwdot", "Kpdot", "Mqdot", "Nrdot"))
    u, v, w, pp, q, r = nu
    k = linear_blocks
    return np.array([
        [0, 0, 0, 0, -k * Zw * w, k * Yv * v],
        [0, 0, 0, k * Zw * w, 0, -k * Xu * u],
        [0, 0, 0, -k * Yv * v, k * Xu * u, 0],
        [0, -k * Zw * w, k * Yv * v, 0, -Nr * r, Mq * q],
        [k * Zw * w, 0, -k * Xu * u, Nr * r, 0, -Kp * pp],
        [-k * Yv * v, k * Xu * u, 0, -Mq * q, Kp * pp, 0]])


@pytest.mark.parametrize("munk_factor", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("r_g", [(0.0, 0.0, 0.0), (0.05, -0.02, 0.03)])
def test_coriolis_force_does_no_work(r_g, munk_factor):
    """nu^T C(nu) nu = 0 for the Coriolis force the vehicle computes (marine.coriolis_force)."""
    rng = np.random.default_rng(1)
    v = Vehicle(xg=r_g[0], yg=r_g[1], zg=r_g[2])
    for M in (v.M_RB, v.M_A, v.M):
        scale = np.max(np.abs(M))
        for _ in range(20):
            nu = rng.normal(size=6)
            assert abs(nu @ marine.coriolis_force(M, nu, munk_factor)) <= 1e-12 * scale * (nu @ nu)


@pytest.mark.parametrize("munk_factor", [0.0, 1.0])
@pytest.mark.parametrize("r_g", [(0.0, 0.0, 0.0), (0.05, -0.02, 0.03)])
def test_vehicle_coriolis_forces_are_fossens_explicit_forms(r_g, munk_factor):
    """With no damping, restoring force or input, M nu' = -(C_RB(nu) + C_A(nu)) nu. Checked on
    the scalar right-hand side that step() integrates, against Fossen's eqs. 3.60 and 6.43."""
    rng = np.random.default_rng(2)
    r_g = np.array(r_g)
    v = Vehicle(**NO_DAMPING, **EXACTLY_NEUTRAL, munk_factor=munk_factor,
                xg=r_g[0], yg=r_g[1], zg=r_g[2], xb=r_g[0], yb=r_g[1], zb=r_g[2])
    m, I_o = GEN2["m"], np.array(v.M_RB)[3:, 3:]
    for _ in range(20):
        nu = rng.normal(size=6)
        eta = np.concatenate([rng.normal(size=3), rng.uniform(-1.0, 1.0, 3)])
        nu_dot = np.array(v._rhs(list(eta) + list(nu), [0.0] * 6, [0.0] * 3)[6:])
        expected = -(fossen_rigid_body_coriolis_force(m, I_o, r_g, nu)
                     + fossen_added_mass_coriolis(GEN2, nu, munk_factor) @ nu)
        assert np.allclose(v.M @ nu_dot, expected, rtol=0, atol=1e-12 * m * (nu @ nu))
        np.testing.assert_allclose(v.accelerations(eta, nu, np.zeros(6)), nu_dot, rtol=1e-12, atol=1e-12)


def test_rigid_body_inertia_obeys_parallel_axis_theorem():
    r_g = np.array([0.05, -0.02, 0.03])
    v = Vehicle(xg=r_g[0], yg=r_g[1], zg=r_g[2])
    m = GEN2["m"]
    expected = np.diag([GEN2["Ix"], GEN2["Iy"], GEN2["Iz"]]) + m * (r_g @ r_g * np.eye(3) - np.outer(r_g, r_g))
    M = np.array(v.M)
    assert np.allclose(np.array(v.M_RB)[3:, 3:], expected, rtol=1e-14, atol=0)
    assert np.allclose(M, M.T, rtol=0, atol=1e-15 * np.max(np.abs(M)))
    assert np.all(np.linalg.eigvalsh(M) > 0)


@pytest.mark.parametrize("c_a", C_A_CASES)
@pytest.mark.parametrize("r_g", [(0.0, 0.0, 0.0), (0.05, -0.02, 0.03)])
def test_kinetic_energy_conserved_without_damping_and_restoring(r_g, c_a):
    # restoring neutral: W = B and CB at the CG, so g(eta) = 0 for every attitude
    v = Vehicle(**NO_DAMPING, **EXACTLY_NEUTRAL, **initial(nu=GENERIC_NU), **c_a,
                xg=r_g[0], yg=r_g[1], zg=r_g[2], xb=r_g[0], yb=r_g[1], zb=r_g[2])
    assert np.all(np.array(marine.restoring_forces([0, 0, 0, 0.3, -0.4, 1.0], v.W, v.B, v.r_g, v.r_b)) == 0.0)
    assert np.all(GENERIC_NU != 0)
    energy0 = v.kinetic_energy()
    assert energy0 == pytest.approx(0.5 * GENERIC_NU @ v.M @ GENERIC_NU, rel=1e-15)
    energies = []
    for _ in range(20):
        v.step(0.5, np.zeros(6))
        energies.append(v.kinetic_energy())
    assert np.max(np.abs(np.array(energies) / energy0 - 1.0)) < 1e-6
    # and it really moved: the rotation is not a trivial steady spin
    assert np.max(np.abs(v.nu - GENERIC_NU)) > 1e-2


# -- 2b. torque-free motion conserves the impulse (Kirchhoff) ------------------------
TUMBLE = dict(phi0=0.3, theta0=0.5, psi0=-0.7, p0=0.8, q0=-0.5, r0=0.6)
# CB at the CG and W = B: no restoring moment at any attitude
TORQUE_FREE = dict(NO_DAMPING, **EXACTLY_NEUTRAL, zb=0.0, h_max=0.005)  # tolerances below are RK4 error at 5 ms


def inertial_impulse(v):
    """(linear, angular about the earth origin) impulse of body and water in earth axes:
    R [M11 v + M12 w], R [M21 v + M22 w] + p x R [M11 v + M12 w] (Kirchhoff)."""
    R, M = np.array(marine.rotation_body_to_ned(*v.eta[3:])), np.array(v.M)
    P_b = M[:3] @ v.nu
    H_b = M[3:] @ v.nu
    linear = R @ P_b
    return linear, R @ H_b + np.cross(v.eta[:3], linear)


def test_torque_free_rotation_conserves_angular_momentum_and_energy():
    """Spinning from rest in translation, no torque: the angular momentum R (I + I_A) omega is
    fixed in earth axes and the energy is constant, while the body rates keep changing. The
    Euler-angle kinematics (R from the integrated angles) and the gyroscopic term omega x I omega
    both enter; either one wrong moves the inertial angular momentum."""
    v = Vehicle(**TORQUE_FREE, **TUMBLE)
    _, h0 = inertial_impulse(v)
    energy0 = v.kinetic_energy()
    nu0 = np.array(v.nu)
    for _ in range(40):
        v.step(0.25, np.zeros(6))
        _, h = inertial_impulse(v)
        assert np.allclose(h, h0, rtol=0, atol=1e-8 * np.linalg.norm(h0))
        assert v.kinetic_energy() == pytest.approx(energy0, rel=1e-9)
        assert v.nu[:3] == [0.0, 0.0, 0.0]                   # no translation is excited
    assert np.max(np.abs(v.nu[3:] - nu0[3:])) > 0.1        # the body rates did change
    assert np.ptp([v.eta[4], TUMBLE["theta0"]]) > 1e-3     # and the pitch with them


def test_torque_free_rotation_of_the_axisymmetric_hull_precesses_at_eulers_rate():
    """Euler's equations for I_y = I_z = I_t (body and added inertia): p stays constant and
    (q, r) turns at Omega = (I_t - I_x) p / I_t: q = q0 cos(Omega t) + r0 sin(Omega t)."""
    v = Vehicle(**TORQUE_FREE, **TUMBLE)
    I_x = GEN2["Ix"] - GEN2["Kpdot"]
    I_t = GEN2["Iy"] - GEN2["Mqdot"]
    assert I_t == GEN2["Iz"] - GEN2["Nrdot"]
    p0, q0, r0 = TUMBLE["p0"], TUMBLE["q0"], TUMBLE["r0"]
    omega = (I_t - I_x) * p0 / I_t
    for k in range(1, 21):
        v.step(0.5, np.zeros(6))
        t = 0.5 * k
        expected = [p0, q0 * math.cos(omega * t) + r0 * math.sin(omega * t),
                    r0 * math.cos(omega * t) - q0 * math.sin(omega * t)]
        assert np.allclose(v.nu[3:], expected, rtol=0, atol=1e-9)
    assert omega * 10.0 > 2 * math.pi         # more than a full turn of (q, r) in 10 s


@pytest.mark.parametrize("r_g", [(0.0, 0.0, 0.0), (0.03, -0.02, 0.01)])
def test_body_in_ideal_fluid_conserves_its_impulse(r_g):
    """With the full added-mass Coriolis matrix (munk_factor = 1) and no damping or restoring
    force the hull is Kirchhoff's body in ideal fluid: linear and angular impulse are fixed in
    earth axes, the energy is constant (Lamb, Hydrodynamics, sec. 124)."""
    v = Vehicle(**dict(TORQUE_FREE, munk_factor=1.0, xg=r_g[0], yg=r_g[1], zg=r_g[2],
                       xb=r_g[0], yb=r_g[1], zb=r_g[2], u0=0.3, v0=-0.1, w0=0.2, **TUMBLE))
    P0, H0 = inertial_impulse(v)
    energy0 = v.kinetic_energy()
    for _ in range(20):
        v.step(0.25, np.zeros(6))
        P, H = inertial_impulse(v)
        assert np.allclose(P, P0, rtol=0, atol=1e-8 * np.linalg.norm(P0))
        assert np.allclose(H, H0, rtol=0, atol=1e-8 * np.linalg.norm(H0))
        assert v.kinetic_energy() == pytest.approx(energy0, rel=1e-9)


@pytest.mark.parametrize("attitude", [(0.0, 0.0, 0.0), (0.4, -0.6, 2.0), (-1.2, 1.1, -0.3)])
def test_euler_angle_rates_turn_the_rotation_matrix_as_the_body_rates_do(attitude):
    """dR/dt = R S(omega): the angle rates of the scalar right-hand side (what step() integrates)
    and of kinematics() move R_b^n, to first order, as the body rates rotate the body."""
    rng = np.random.default_rng(7)
    v = Vehicle()
    eta = np.array([0.0, 0.0, 0.0, *attitude])
    h = 1e-6
    for _ in range(10):
        nu = np.concatenate([np.zeros(3), rng.normal(size=3)])
        R = np.array(marine.rotation_body_to_ned(*eta[3:]))
        expected = R @ np.array(marine.skew(nu[3:]))
        for angle_rates in (np.array(v._rhs(list(eta) + list(nu), [0.0] * 6, [0.0] * 3)[3:6]),
                            np.array(v.kinematics(eta, nu)[3:])):
            R_plus = np.array(marine.rotation_body_to_ned(*(eta[3:] + h * angle_rates)))
            R_minus = np.array(marine.rotation_body_to_ned(*(eta[3:] - h * angle_rates)))
            assert np.allclose((R_plus - R_minus) / (2 * h), expected, rtol=0, atol=1e-8)


def test_spin_about_the_earth_vertical_changes_only_the_heading():
    """A body pitched and rolled turning about the earth's vertical at Omega has body rates
    R^T [0 0 Omega]; its roll and pitch stay, its heading grows at Omega (not Omega cos^2 theta)."""
    v = Vehicle()
    omega = 0.7
    for phi, theta in ((0.3, 0.6), (-0.5, -1.0), (0.0, 1.3)):
        R = np.array(marine.rotation_body_to_ned(phi, theta, 0.2))
        nu = np.concatenate([np.zeros(3), R.T @ [0.0, 0.0, omega]])
        x = [0.0, 0.0, 0.0, phi, theta, 0.2] + list(nu)
        assert np.allclose(v._rhs(x, [0.0] * 6, [0.0] * 3)[3:6], [0.0, 0.0, omega], rtol=0, atol=1e-14)


# -- 3. drag only dissipates --------------------------------------------------------
@pytest.mark.parametrize("c_a", C_A_CASES)
def test_drag_only_dissipates_instantaneous_power(c_a):
    rng = np.random.default_rng(4)
    v = Vehicle(zb=0.0, **EXACTLY_NEUTRAL, **c_a)
    eta = np.zeros(6)
    for _ in range(50):
        nu = rng.normal(size=6)
        eta[3:] = rng.uniform(-1.0, 1.0, 3)
        nu_dot = v.accelerations(eta, nu, np.zeros(6))
        power = nu @ v.M @ nu_dot                  # d/dt (0.5 nu^T M nu), M constant
        dissipation = nu @ v.damping(nu)           # nu^T D(nu) nu
        assert power == pytest.approx(-dissipation, rel=1e-10, abs=1e-12)
        assert power <= 0.0
        # each axis of the drag opposes its own velocity
        assert np.all(nu * v.damping(nu) >= 0.0)


def test_drag_only_dissipates_along_a_trajectory():
    v = Vehicle(zb=0.0, **EXACTLY_NEUTRAL, **initial(nu=GENERIC_NU))
    energies = [v.kinetic_energy()]
    for _ in range(100):
        v.step(0.05, np.zeros(6))
        energies.append(v.kinetic_energy())
    energies = np.array(energies)
    assert np.all(np.diff(energies) <= 1e-15 * energies[0])
    assert energies[-1] < 0.5 * energies[0]    # and drag does dissipate


# -- 4. steady heave ----------------------------------------------------------------
def quadratic_terminal_speed(Z, Zw, Zww):
    """Positive root of Z = -Zw w - Zww w^2 (w > 0), by the quadratic formula."""
    a, b = -Zww, -Zw
    if a == 0:
        return Z / b
    return (-b + math.sqrt(b * b + 4 * a * Z)) / (2 * a)


@pytest.mark.parametrize("Z, overrides", [
    (0.684, {}),
    (2.0, {}),
    (0.5, {"Zw": 0.0}),                  # pure quadratic drag
    (0.5, {"Zww": 0.0}),                 # pure linear drag
])
def test_steady_heave_matches_hand_solution(Z, overrides):
    # slowest heave time constant (m - Zwdot) / (dZ/dw) is 2.7 s: 40 s is ~15 of them
    v = Vehicle(h_max=0.05, **EXACTLY_NEUTRAL, **overrides)
    p = v.params
    w_expected = quadratic_terminal_speed(Z, p["Zw"], p["Zww"])
    v.step(40.0, [0, 0, Z, 0, 0, 0])
    assert v.nu[2] == pytest.approx(w_expected, rel=1e-4)
    # residual of the force balance itself
    assert abs(Z + p["Zw"] * v.nu[2] + p["Zww"] * v.nu[2] * abs(v.nu[2])) <= 1e-4 * Z
    # pure heave: nothing else moves
    assert np.max(np.abs(np.delete(state(v), [2, 8]))) <= 1e-12


def test_gen2_heave_calibration_gives_3_1_cm_per_s():
    """Paper Fig. 8: Phi_bias = 45 deg on all four fins -> 3.1 cm/s steady heave."""
    fins = QuasiSteadyFins()
    kappa_zero = np.full(4, 0.180381094061)   # zero still-water thrust
    tau = fins.body_forces(*fins.fin_forces(np.full(4, 45.0), kappa_zero, 0.0))
    assert tau[2] == pytest.approx(4 * 0.0038 * 45, rel=1e-12)
    assert quadratic_terminal_speed(4 * 0.0038 * 45, GEN2["Zw"], GEN2["Zww"]) == pytest.approx(0.031, abs=5e-5)
    v = Vehicle(h_max=0.05)
    v.step(40.0, tau)
    assert v.nu[2] == pytest.approx(0.031, abs=5e-5)


# -- 4b. spin-up from rest: closed-form transients that depend on mass and inertia ----
def riccati_from_rest(F, linear, quadratic, inertia):
    """(speed(t), distance(t)) for inertia x'' = F - linear x' - quadratic x'^2 from rest
    (F, linear, quadratic >= 0, SI).

    With c = -linear / (2 quadratic) and h = sqrt(linear^2 + 4 quadratic F) / (2 quadratic):
    x'(t) = c + h tanh(h quadratic t / inertia + atanh(-c / h)), by substitution; for
    linear = 0 this is x'(t) = sqrt(F / d) tanh(t sqrt(F d) / inertia), d = quadratic.
    """
    c = -linear / (2 * quadratic)
    h = math.sqrt(linear ** 2 + 4 * quadratic * F) / (2 * quadratic)
    phase = math.atanh(-c / h)
    rate = h * quadratic / inertia

    def speed(t):
        return c + h * math.tanh(rate * t + phase)

    def distance(t):
        # int of c + h tanh: c t + (h / rate) [ln cosh(rate t + phase) - ln cosh(phase)]
        return c * t + (h / rate) * (math.log(math.cosh(rate * t + phase)) - math.log(math.cosh(phase)))
    return speed, distance


@pytest.mark.parametrize("set_name, overrides", [("gen2", {}), ("gen2", {"Zw": 0.0}), ("gen1", {})])
def test_heave_from_rest_under_a_constant_force(set_name, overrides):
    """(m - Zwdot) w' = Z + Zw w + Zww w |w|: w(t) = w_ss tanh(t sqrt(Z |Zww|) / (m - Zwdot))
    for Zw = 0, the shifted tanh of riccati_from_rest otherwise."""
    p = Vehicle(parameter_set=set_name).params
    v = Vehicle(parameter_set=set_name, rho=1.0, volume=p["m"], **overrides)
    p = v.params
    Z = 0.684 * p["m"] / GEN2["m"]                 # the heave test's force, scaled with the hull
    inertia = p["m"] - p["Zwdot"]
    speed, distance = riccati_from_rest(Z, -p["Zw"], -p["Zww"], inertia)
    if p["Zw"] == 0.0:
        w_ss = math.sqrt(Z / -p["Zww"])
        assert speed(1.7) == pytest.approx(w_ss * math.tanh(1.7 * math.sqrt(-Z * p["Zww"]) / inertia), rel=1e-12)
    time_constant = inertia / math.sqrt(p["Zw"] ** 2 - 4 * p["Zww"] * Z)   # 1 / (h d / inertia)
    dt = time_constant / 10
    for k in range(1, 31):
        v.step(dt, [0, 0, Z, 0, 0, 0])
        assert v.nu[2] == pytest.approx(speed(k * dt), rel=1e-8)
        assert v.eta[2] == pytest.approx(distance(k * dt), rel=1e-8)
    assert np.max(np.abs(np.delete(state(v), [2, 8]))) <= 1e-12
    # the test tells the vehicle's inertia from the rigid-body mass alone by far
    without_added_mass, _ = riccati_from_rest(Z, -p["Zw"], -p["Zww"], p["m"])
    assert abs(without_added_mass(time_constant) - speed(time_constant)) > 1e4 * 1e-8 * speed(time_constant)


@pytest.mark.parametrize("set_name", ["gen2", "gen1"])
def test_yaw_spin_up_from_rest_under_a_constant_moment(set_name):
    """(Iz - Nrdot) r' = N + Nrr r |r| (Nr = 0): r(t) = r_ss tanh(t sqrt(N |Nrr|) / (Iz - Nrdot)),
    psi(t) = ((Iz - Nrdot) / |Nrr|) ln cosh(t sqrt(N |Nrr|) / (Iz - Nrdot))."""
    p = Vehicle(parameter_set=set_name).params
    v = Vehicle(parameter_set=set_name, rho=1.0, volume=p["m"])
    assert p["Nr"] == 0.0
    N = 0.42 * (p["m"] / GEN2["m"]) ** (5 / 3)    # the yaw test's moment, scaled with the hull
    inertia, d = p["Iz"] - p["Nrdot"], -p["Nrr"]
    rate = math.sqrt(N * d) / inertia
    r_ss = math.sqrt(N / d)
    dt = 0.1 / rate
    for k in range(1, 31):
        v.step(dt, [0, 0, 0, 0, 0, N])
        t = k * dt
        assert v.nu[5] == pytest.approx(r_ss * math.tanh(rate * t), rel=1e-8)
        assert v.eta[5] == pytest.approx(inertia / d * math.log(math.cosh(rate * t)), rel=1e-8)
    assert np.max(np.abs(np.delete(state(v), [5, 11]))) <= 1e-12


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_small_attitude_disturbance_decays_as_a_damped_oscillator(axis):
    """Linear damping only (Mqq = Kpp = 0), small angle: I a'' + c a' + BG W a = 0 with
    I = Iy - Mqdot, c = -Mq in pitch (Ix - Kpdot, -Kp in roll):
    a(t) = a0 exp(-zeta w t) (cos(w_d t) + zeta w / w_d sin(w_d t))."""
    angle0 = 1e-3
    name = {"pitch": "theta0", "roll": "phi0"}[axis]
    v = Vehicle(Mqq=0.0, Kpp=0.0, **EXACTLY_NEUTRAL, **{name: angle0})
    p = v.params
    if axis == "pitch":
        inertia, damping, index = p["Iy"] - p["Mqdot"], -p["Mq"], 4
    else:
        inertia, damping, index = p["Ix"] - p["Kpdot"], -p["Kp"], 3
    stiffness = (p["zg"] - p["zb"]) * v.W
    decay = damping / (2 * inertia)
    w_d = math.sqrt(stiffness / inertia - decay ** 2)
    for k in range(1, 41):
        v.step(0.1, np.zeros(6))
        t = 0.1 * k
        expected = angle0 * math.exp(-decay * t) * (math.cos(w_d * t) + decay / w_d * math.sin(w_d * t))
        # sin(a) = a to 1.7e-7 relative at 1 mrad
        assert v.eta[index] == pytest.approx(expected, abs=1e-6 * angle0)
    assert decay * 4.0 > 0.5           # the damping is visible over the run


# -- 5. mirror symmetry -------------------------------------------------------------
def test_mirrored_forces_give_mirrored_motion():
    tau = np.array([2.0, 0.5, 0.3, 0.05, 0.1, 0.2])
    eta0 = np.array([0.0, 0.1, 0.2, 0.1, -0.05, 0.3])
    nu0 = np.array([0.1, 0.05, -0.02, 0.2, 0.1, -0.1])
    x0 = np.concatenate([eta0, nu0])
    mirrored_x0 = STATE_MIRROR * x0
    a = simulate(Vehicle(h_max=0.02, **initial(nu=nu0, eta=eta0)), tau, 6.0, 0.2)
    b = simulate(Vehicle(h_max=0.02, **initial(nu=mirrored_x0[6:], eta=mirrored_x0[:6])),
                 FORCE_MIRROR * tau, 6.0, 0.2)
    assert np.max(np.abs(b - STATE_MIRROR * a)) <= 1e-10
    assert np.max(np.abs(a[:, [1, 3, 5, 7, 9, 11]])) > 1e-2   # the sign-changing states did move


def test_mirrored_fin_commands_give_mirrored_body_forces_and_motion():
    fins = QuasiSteadyFins()
    phi = np.array([10.0, -20.0, 30.0, 5.0])      # LF LB RF RB
    kappa = np.array([0.1, 0.9, 0.5, 0.3])
    swap = [2, 3, 0, 1]                           # LF<->RF, LB<->RB
    for U in (0.0, 0.2):
        tau = np.array(fins.body_forces(*fins.fin_forces(phi, kappa, U)))
        tau_m = np.array(fins.body_forces(*fins.fin_forces(phi[swap], kappa[swap], U)))
        assert np.allclose(tau_m, FORCE_MIRROR * tau, rtol=0, atol=1e-12)
        assert np.max(np.abs(tau[[1, 3, 5]])) > 1e-2
    a = simulate(Vehicle(h_max=0.02), tau, 5.0, 0.5)
    b = simulate(Vehicle(h_max=0.02), tau_m, 5.0, 0.5)
    assert np.max(np.abs(b - STATE_MIRROR * a)) <= 1e-10


# -- 6. righting --------------------------------------------------------------------
def test_restoring_moment_sign_small_angles():
    v = Vehicle(**EXACTLY_NEUTRAL)
    BG = v.r_g[2] - v.r_b[2]
    assert BG == pytest.approx(0.01, rel=1e-12)
    for angle in (1 * DEG, -1 * DEG, 5 * DEG):
        # pitch alone: moment on the vehicle -g[4] = -BG W sin(theta)
        g = marine.restoring_forces(np.array([0, 0, 0, 0, angle, 0]), v.W, v.B, v.r_g, v.r_b)
        assert -g[4] == pytest.approx(-BG * v.W * math.sin(angle), rel=1e-12)
        qdot = v.accelerations(np.array([0, 0, 0, 0, angle, 0]), np.zeros(6), np.zeros(6))[4]
        assert qdot == pytest.approx(-BG * v.W * math.sin(angle) / (GEN2["Iy"] - GEN2["Mqdot"]), rel=1e-12)
        # roll alone: -g[3] = -BG W sin(phi)
        g = marine.restoring_forces(np.array([0, 0, 0, angle, 0, 0]), v.W, v.B, v.r_g, v.r_b)
        assert -g[3] == pytest.approx(-BG * v.W * math.sin(angle), rel=1e-12)
        pdot = v.accelerations(np.array([0, 0, 0, angle, 0, 0]), np.zeros(6), np.zeros(6))[3]
        assert pdot == pytest.approx(-BG * v.W * math.sin(angle) / (GEN2["Ix"] - GEN2["Kpdot"]), rel=1e-12)
        assert np.sign(pdot) == -np.sign(angle)


def test_pitched_and_rolled_vehicle_rights_itself():
    v = Vehicle(h_max=0.02, phi0=20 * DEG, theta0=20 * DEG)
    v.step(30.0, np.zeros(6))
    assert abs(v.eta[3]) < 0.5 * DEG
    assert abs(v.eta[4]) < 0.5 * DEG


def test_cg_above_cb_is_unstable():
    v = Vehicle(h_max=0.02, zb=+0.01, theta0=1 * DEG)     # CB now below the CG
    for _ in range(20):
        v.step(0.5, np.zeros(6))
        if abs(v.eta[4]) > 10 * DEG:
            break
    assert v.eta[4] > 10 * DEG      # the tilt grows, in the direction it started


def test_undamped_small_roll_oscillates_at_the_linear_frequency():
    """phi'' = -BG W phi / (Ix - Kpdot): phi(t) = phi0 cos(omega t)."""
    phi0 = 0.01
    v = Vehicle(Kp=0.0, Kpp=0.0, phi0=phi0, **EXACTLY_NEUTRAL)
    omega = math.sqrt(0.01 * v.W / (GEN2["Ix"] - GEN2["Kpdot"]))
    for k in range(1, 21):
        v.step(0.1, np.zeros(6))
        assert v.eta[3] == pytest.approx(phi0 * math.cos(omega * 0.1 * k), abs=1e-3 * phi0)


# -- 7. gimbal lock -----------------------------------------------------------------
def test_gimbal_lock_error_is_a_value_error():
    assert issubclass(marine.GimbalLockError, ValueError)
    with pytest.raises(marine.GimbalLockError, match="too close to"):
        marine.euler_rate_matrix(0.0, math.pi / 2)


@pytest.mark.parametrize("theta_deg", [89.9, 90.0, -89.9, 90.1])
def test_kinematics_near_vertical_raise(theta_deg):
    v = Vehicle(theta0=theta_deg * DEG)
    with pytest.raises(marine.GimbalLockError, match=r"theta = -?\d+\.\d+ deg"):
        v.kinematics(v.eta, v.nu)
    with pytest.raises(marine.GimbalLockError):
        v.step(0.01, np.zeros(6))


def test_kinematics_at_89_deg_are_still_finite():
    v = Vehicle(theta0=89.0 * DEG, **initial(nu=GENERIC_NU))
    assert np.all(np.isfinite(v.kinematics(v.eta, v.nu)))


def test_pitching_through_the_vertical_raises_and_keeps_the_last_good_state():
    v = Vehicle(theta0=85.0 * DEG, q0=1.0)
    before = state(v).copy()
    with pytest.raises(ValueError, match="singular"):
        v.step(0.5, np.zeros(6))
    assert np.array_equal(state(v), before)


# -- 8. bad parameters --------------------------------------------------------------
@pytest.mark.parametrize("name, value, why", [
    ("m", 0.0, "out of range"),
    ("m", -1.0, "out of range"),
    ("m", float("nan"), "not finite"),
    ("Ix", 0.0, "out of range"),
    ("Ix", -0.1, "out of range"),
    ("h_max", 0.0, "out of range"),
    ("h_max", -0.01, "out of range"),
    ("volume", float("inf"), "not finite"),
])
def test_bad_parameters_raise_naming_parameter_and_value(name, value, why):
    with pytest.raises(ValueError, match=rf"parameter {name} = {re.escape(repr(value))}\b.*{why}"):
        Vehicle(**{name: value})


def test_unknown_parameter_raises():
    with pytest.raises(ValueError, match="unknown parameter 'mass'"):
        Vehicle(mass=15.0)


# -- 9. water current ---------------------------------------------------------------
def test_vehicle_at_rest_in_current_follows_the_quadratic_drag_law():
    """Pure surge: (m - Xudot) u_r' = Xuu |u_r| u_r  =>  u_r(t) = u_r0 / (1 + k |u_r0| t)."""
    c = 0.3
    v = Vehicle(h_max=0.05, **EXACTLY_NEUTRAL)
    k = -GEN2["Xuu"] / (GEN2["m"] - GEN2["Xudot"])
    for k_step in range(1, 7):
        v.step(5.0, np.zeros(6), [c, 0, 0])
        t = 5.0 * k_step
        u_r = -c / (1 + k * c * t)
        assert v.nu[0] == pytest.approx(c + u_r, rel=1e-6)
    assert np.max(np.abs(v.nu[1:])) <= 1e-12


@pytest.mark.parametrize("psi0", [0.0, 30 * DEG])
def test_vehicle_at_rest_in_current_ends_up_drifting_with_it(psi0):
    current = np.array([0.3, 0.0, 0.0])
    # linear surge and sway drag so that the relative velocity decays exponentially
    v = Vehicle(h_max=0.05, Xu=-10.0, Yv=-10.0, psi0=psi0, **EXACTLY_NEUTRAL)
    v.step(60.0, np.zeros(6), current)
    R = np.array(marine.rotation_body_to_ned(*v.eta[3:]))
    assert np.allclose(R @ v.nu[:3], current, rtol=0, atol=1e-6)      # earth-fixed velocity -> current
    assert np.allclose(v.nu[:3], R.T @ current, rtol=0, atol=1e-6)    # relative velocity -> 0
    if psi0 == 0.0:
        assert v.nu[0] == pytest.approx(0.3, abs=1e-6)
        assert np.max(np.abs(v.nu[1:])) <= 1e-12
    # (at an angle to the flow an added-mass Munk moment may turn the hull on the way)


def test_vehicle_moving_with_the_current_feels_no_force():
    v = Vehicle(u0=0.3, h_max=0.05, **EXACTLY_NEUTRAL)
    assert np.max(np.abs(v.accelerations(v.eta, v.nu, np.zeros(6), np.array([0.3, 0, 0])))) <= 1e-15
    v.step(10.0, np.zeros(6), [0.3, 0, 0])
    assert v.nu[0] == pytest.approx(0.3, abs=1e-12)
    assert np.max(np.abs(v.nu[1:])) <= 1e-12
    assert v.eta[0] == pytest.approx(3.0, abs=1e-10)


@pytest.mark.parametrize("c_a", C_A_CASES)
def test_uniform_current_is_galilean_invariant(c_a):
    """A constant uniform current is an inertial frame moving at c: the motion relative to
    the water is the still-water motion, the earth-fixed position is shifted by c t."""
    current = np.array([0.3, -0.2, 0.1])
    tau = np.array([1.0, 0.2, 0.4, 0.02, -0.05, 0.1])
    eta0 = np.array([0.0, 0.0, 0.5, 0.2, -0.1, 0.7])
    nu0 = np.array([0.2, -0.1, 0.05, 0.3, -0.2, 0.4])
    r_g = dict(xg=0.02, yg=-0.01, zg=0.01, h_max=0.005, **c_a)   # an off-origin CG exercises C_RB fully
    still = Vehicle(**r_g, **initial(nu=nu0, eta=eta0))
    R0 = np.array(marine.rotation_body_to_ned(*eta0[3:]))
    moving0 = nu0 + np.concatenate([R0.T @ current, np.zeros(3)])
    flowing = Vehicle(**r_g, **initial(nu=moving0, eta=eta0))
    # The two runs integrate different coordinates, so they differ by RK4's truncation
    # error (1e-8 at h_max = 5 ms over 2 s, shrinking as h^4): tolerance 1e-7.
    for k in range(1, 5):
        still.step(0.5, tau)
        flowing.step(0.5, tau, current)
        t = 0.5 * k
        assert np.allclose(flowing.eta[:3] - current * t, still.eta[:3], rtol=0, atol=1e-7)
        assert np.allclose(flowing.eta[3:], still.eta[3:], rtol=0, atol=1e-7)
        R = np.array(marine.rotation_body_to_ned(*flowing.eta[3:]))
        assert np.allclose(flowing.nu[:3] - R.T @ current, still.nu[:3], rtol=0, atol=1e-7)
        assert np.allclose(flowing.nu[3:], still.nu[3:], rtol=0, atol=1e-7)
    assert np.max(np.abs(still.nu - nu0)) > 1e-2


# -- 10. integration ----------------------------------------------------------------
MANOEUVRE = dict(phi0=0.3, theta0=-0.2, psi0=1.0, u0=0.5, v0=-0.1, w0=0.05, p0=0.4, q0=-0.3, r0=0.5)
MANOEUVRE_TAU = np.array([2.0, 0.5, 0.7, 0.05, 0.1, 0.2])


def test_communication_step_does_not_change_the_result():
    one = Vehicle(h_max=0.005, **MANOEUVRE)
    one.step(1.0, MANOEUVRE_TAU)
    many = Vehicle(h_max=0.005, **MANOEUVRE)
    for _ in range(100):
        many.step(0.01, MANOEUVRE_TAU)
    assert np.max(np.abs(state(one) - state(many))) <= 1e-9
    # a communication step that is no multiple of h_max gets substeps no longer than h_max
    odd = Vehicle(h_max=0.005, **MANOEUVRE)
    for _ in range(81):
        odd.step(1.0 / 81, MANOEUVRE_TAU)
    assert np.max(np.abs(state(one) - state(odd))) <= 1e-9


def test_rk4_is_fourth_order_and_h_max_sets_the_accuracy():
    def run(h):
        v = Vehicle(h_max=h, **MANOEUVRE)
        v.step(1.0, MANOEUVRE_TAU)
        return state(v)
    reference = run(0.00125)
    errors = {h: np.max(np.abs(run(h) - reference)) for h in (0.005, 0.01, 0.02)}
    order = math.log2(errors[0.02] / errors[0.01])
    assert 3.5 < order < 4.5
    assert errors[0.005] < 1e-8      # the default h_max is accurate to ~1e-9


# -- the paper's open-loop steady states, through the fins ---------------------------
def test_full_forward_gait_reaches_1_2_m_per_s():
    """Fig. 13: 4 (f_T0(1) + slope U) = -Xuu U^2 at U = 1.2 m/s (surge drag only)."""
    fins = QuasiSteadyFins()
    U = 1.2
    thrust = 4 * (1.76 + fins.params["thrust_flow_slope"] * U)
    assert thrust == pytest.approx(-GEN2["Xuu"] * U * U - GEN2["Xu"] * U, rel=1e-6)
    # closed through the fins' flow dependence: U = the surge speed relative to the water
    v = Vehicle(h_max=0.05, **EXACTLY_NEUTRAL)
    for _ in range(400):
        tau = fins.body_forces(*fins.fin_forces(np.zeros(4), np.ones(4), v.outputs(np.zeros(6))["u_r"]))
        v.step(0.1, tau)
    assert v.nu[0] == pytest.approx(1.2, rel=1e-4)
    assert np.max(np.abs(v.nu[1:])) <= 1e-12          # a pure surge stays a pure surge


def test_yaw_gait_turns_at_37_deg_per_s():
    """Fig. 9/15: N = 4 * 0.7 N * 0.15 m against yaw drag, -Nr r - Nrr r^2 = N."""
    fins = QuasiSteadyFins()
    kappa = np.array([0.4, 0.4, 0.0, 0.0])          # left forward (reduced), right reverse
    v = Vehicle(h_max=0.02, **EXACTLY_NEUTRAL)
    N = 4 * 0.7 * 0.15
    r_expected = quadratic_terminal_speed(N, GEN2["Nr"], GEN2["Nrr"])   # same quadratic balance
    for _ in range(100):
        tau = fins.body_forces(*fins.fin_forces(np.zeros(4), kappa, v.outputs(np.zeros(6))["u_r"]))
        v.step(0.2, tau)
    assert v.nu[5] == pytest.approx(r_expected, rel=1e-4)
    assert np.degrees(v.nu[5]) == pytest.approx(37.0, abs=0.5)
    assert np.max(np.abs(v.nu[:5])) <= 1e-9


# -- the scalar right-hand side used by step() is the numpy one ----------------------------
@pytest.mark.parametrize("munk_factor", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("r_g", [(0.0, 0.0, 0.0), (0.05, -0.02, 0.03)])
def test_scalar_right_hand_side_equals_the_numpy_equations(munk_factor, r_g):
    v = Vehicle(munk_factor=munk_factor, xg=r_g[0], yg=r_g[1], zg=r_g[2], xb=0.01, yb=-0.01, zb=-0.02)
    rng = np.random.default_rng(11)
    for _ in range(50):
        x = rng.normal(size=12)
        x[4] = rng.uniform(-1.3, 1.3)
        tau, current = rng.normal(size=6), rng.normal(size=3)
        np.testing.assert_allclose(v._rhs(list(x), list(tau), list(current)),
                                   v.derivatives(x, tau, current), rtol=1e-12, atol=1e-12)
