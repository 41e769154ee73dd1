"""Physics of the complete hydrodynamic vehicle (variant 6dof_full, fmus/vehicle/model_6dof_full.py).

Every expected value is worked out here from the textbook formula (Lamb's
spheroid coefficients, the Munk moment, Whicker & Fehlner's lift slope, the
stroke average, the strip integral), not from the model's own output.
"""
import math

import numpy as np
import pytest
from scipy import integrate

from cosim.reports.derivation import Hull
from fmus.common import marine
from fmus.fins.model import QuasiSteadyFins
from fmus.vehicle.model import Vehicle
from fmus.vehicle.model_6dof_full import SPECS, FullVehicle, bessel_j0, low_aspect_ratio_lift_slope, stroke_projections
from fmus.vehicle.slave import VehicleSlave
from fmus.vehicle.slave_6dof_full import FullVehicleSlave

FULL = FullVehicle().params
DEFAULT = Vehicle().params


# -- added mass: Lamb's k-factors ------------------------------------------------------------
@pytest.mark.parametrize("ratio, k1, k2, k_rot", [
    (2.0, 0.209, 0.702, 0.240),     # Lamb's table (as reprinted, read to its three digits)
    (4.0, 0.082, 0.860, 0.608),
    (6.0, 0.045, 0.918, 0.764),
    (8.0, 0.029, 0.945, 0.840),
])
def test_lamb_coefficients_match_lambs_table(ratio, k1, k2, k_rot):
    got = Hull(L=2 * ratio, D=2.0, rho=1000.0).lamb_coefficients()
    np.testing.assert_allclose(got, (k1, k2, k_rot), rtol=0, atol=3e-3)


def test_lamb_coefficients_tend_to_the_sphere():
    """A sphere carries half its displaced mass in every translation and none in rotation."""
    k1, k2, k_rot = Hull(L=2.0002, D=2.0, rho=1000.0).lamb_coefficients()
    assert k1 == pytest.approx(0.5, abs=1e-3) and k2 == pytest.approx(0.5, abs=1e-3)
    assert k_rot == pytest.approx(0.0, abs=1e-3)


def test_added_mass_is_lambs_and_strip_theory_overstates_the_munk_coefficient_by_about_10_percent():
    m = DEFAULT["m"]
    k1, k2, k_rot = Hull(L=1.01, D=0.17, rho=1000.0).lamb_coefficients()
    assert FULL["Xudot"] == pytest.approx(-k1 * m, rel=1e-12)
    assert FULL["Yvdot"] == FULL["Zwdot"] == pytest.approx(-k2 * m, rel=1e-12)
    displaced_inertia = m * (0.505 ** 2 + 0.085 ** 2) / 5
    assert FULL["Mqdot"] == FULL["Nrdot"] == pytest.approx(-k_rot * displaced_inertia, rel=1e-12)
    strip, lamb = DEFAULT["Zwdot"] - DEFAULT["Xudot"], FULL["Zwdot"] - FULL["Xudot"]
    assert 1.09 < strip / lamb < 1.11
    assert FULL["munk_factor"] == 1.0


# -- the Munk moment ----------------------------------------------------------------------------
@pytest.mark.parametrize("u, w", [(1.2, 0.05), (0.5, -0.1), (-0.3, 0.02)])
def test_pitch_moment_is_the_munk_moment_plus_the_hull_lift(u, w):
    """In pure u, w (no rotation, level) the pitch moment is the Munk moment -(Zwdot - Xudot) u w
    and the hull lift's -x_cp Z_L (x_cp aft of the CG in the direction of travel); the fins (fore
    and aft of the CG alike) and the cross-flow strips (symmetric hull) add none."""
    v = FullVehicle()      # level: no restoring moment; CG at the origin: M is diagonal
    nu = np.array([u, 0.0, w, 0.0, 0.0, 0.0])
    qdot = v.accelerations(np.zeros(6), nu, np.zeros(6))[4]
    munk = -(FULL["Zwdot"] - FULL["Xudot"]) * u * w
    hull_lift_force = -0.5 * FULL["rho"] * FULL["D_hull"] ** 2 * FULL["hull_lift_slope"] * abs(u) * w
    lever = FULL["x_hull_lift"] * math.copysign(1.0, u)   # aft in the direction of travel
    expected = munk - lever * hull_lift_force
    assert qdot * (FULL["Iy"] - FULL["Mqdot"]) == pytest.approx(expected, rel=1e-12)
    # the Munk part alone is the closed form (Zwdot - Xudot) u w of C_A, destabilising: nose up for u w > 0
    assert marine.coriolis_force(v.M_A, nu)[4] == pytest.approx((FULL["Zwdot"] - FULL["Xudot"]) * u * w, rel=1e-12)
    assert np.sign(munk) == np.sign(u * w)


def test_yaw_moment_is_the_munk_moment_plus_the_hull_lift():
    v = FullVehicle()
    u, sway = 1.0, 0.04
    force = v.added_forces([u, sway, 0.0, 0.0, 0.0, 0.0])
    c = 0.5 * FULL["rho"] * FULL["D_hull"] ** 2 * FULL["hull_lift_slope"]
    cross = 0.5 * FULL["rho"] * FULL["Cd_cross"] * math.pi / 4 * FULL["L_hull"] * FULL["D_hull"]
    fins = 4 * 0.5 * FULL["rho"] * v.fin_area * v.fin_lift_slope * v.P_yy
    assert force[1] == pytest.approx(-c * u * sway - fins * u * sway - cross * sway * sway, rel=1e-12)
    assert force[5] == pytest.approx(FULL["x_hull_lift"] * -c * u * sway, rel=1e-9)   # fins and strips: none
    nu = np.array([u, sway, 0, 0, 0, 0])
    munk_yaw = -marine.coriolis_force(v.M_A, nu)[5]
    assert munk_yaw == pytest.approx((FULL["Yvdot"] - FULL["Xudot"]) * u * sway, rel=1e-12)


# -- the fins' lift slope ---------------------------------------------------------------------
def test_whicker_fehlner_lift_slope_and_its_limits():
    # AR_e = 2 * 0.13 / 0.10 = 2.6: 1.8 pi 2.6 / (1.8 + sqrt(2.6^2 + 4)), by hand 2.894 per rad
    assert low_aspect_ratio_lift_slope(2.6) == pytest.approx(14.7027 / 5.0802, rel=1e-4)
    assert FullVehicle().fin_lift_slope == pytest.approx(low_aspect_ratio_lift_slope(2.6), rel=1e-12)
    # slender-wing theory (Jones): pi AR / 2 as AR -> 0, to the formula's 5 %
    assert low_aspect_ratio_lift_slope(1e-3) / (math.pi * 1e-3 / 2) == pytest.approx(1.0, abs=0.06)
    # lifting-line limit: below 2 pi for any finite aspect ratio
    assert low_aspect_ratio_lift_slope(1e3) < 2 * math.pi


def test_stroke_projections_are_the_cycle_averages_of_the_flapping_fins_plane():
    for amplitude in (0.0, 30.0, 45.0, 80.0):
        t = np.linspace(0.0, 1.0, 200001)
        theta = math.radians(amplitude) * np.sin(2 * math.pi * t)
        P_yy, P_zz = stroke_projections(amplitude)
        assert P_yy == pytest.approx(integrate.trapezoid(np.sin(theta) ** 2, t), abs=1e-9)
        assert P_zz == pytest.approx(integrate.trapezoid(np.cos(theta) ** 2, t), abs=1e-9)
    assert stroke_projections(0.0) == (0.0, 1.0)
    assert bessel_j0(2.404825557695773) == pytest.approx(0.0, abs=1e-12)   # J0's first zero


@pytest.mark.parametrize("U", [0.4, 1.2])
def test_fins_heave_force_is_the_lift_slope_times_the_angle_of_attack(U):
    """Z of the four fins = -4 (1/2 rho S a_L U^2) P_zz alpha with alpha = w / U, and the fore and
    aft fins' moments cancel in pure heave but damp pitch rate: M_q = -4 (1/2 rho S a_L U) P_zz x^2."""
    v = FullVehicle(hull_lift_slope=0.0, Cd_cross=0.0)
    S, a_L, P_zz = v.fin_area, low_aspect_ratio_lift_slope(2 * FULL["fin_span"] / FULL["fin_chord"]), v.P_zz
    w = 0.02
    force = v.lift_forces([U, 0.0, w, 0.0, 0.0, 0.0])
    assert force[2] == pytest.approx(-4 * 0.5 * FULL["rho"] * S * a_L * U ** 2 * P_zz * (w / U), rel=1e-12)
    assert force[4] == pytest.approx(0.0, abs=1e-15)
    q = 0.1
    pitching = v.lift_forces([U, 0.0, 0.0, 0.0, q, 0.0])
    assert pitching[4] == pytest.approx(-4 * 0.5 * FULL["rho"] * S * a_L * U * P_zz * FULL["x_F"] ** 2 * q, rel=1e-12)


def test_at_hover_the_added_lift_vanishes():
    v = FullVehicle()
    lift = v.lift_forces([0.0, 0.1, -0.05, 0.3, 0.2, -0.4])
    assert lift == [0.0] * 6


# -- the cross-flow strips ---------------------------------------------------------------------
def test_cross_flow_strips_are_the_default_diagonal_terms_in_pure_motion():
    v = FullVehicle()
    for axis, name, value in ((1, "Yvv", 0.3), (2, "Zww", -0.2), (4, "Mqq", 0.5), (5, "Nrr", -0.7)):
        nu = [0.0] * 6
        nu[axis] = value
        assert v.cross_flow_forces(nu)[axis] == pytest.approx(DEFAULT[name] * value * abs(value), rel=1e-11)


def test_cross_flow_strips_in_combined_motion_equal_the_integral():
    """Sway and yaw together: the integral of -1/2 rho Cd 2R(x) |v + x r| (v + x r) along the hull."""
    v = FullVehicle()
    sway, yaw = 0.1, 0.5
    a, b = 0.5 * FULL["L_hull"], 0.5 * FULL["D_hull"]
    k = 0.5 * FULL["rho"] * FULL["Cd_cross"]

    def local(x):
        return -k * 2 * b * math.sqrt(max(0.0, 1 - (x / a) ** 2)) * abs(sway + x * yaw) * (sway + x * yaw)

    kink = -sway / yaw          # where the local cross flow changes sign
    Y = sum(integrate.quad(local, lo, hi, epsabs=1e-13)[0] for lo, hi in ((-a, kink), (kink, a)))
    N = sum(integrate.quad(lambda x: x * local(x), lo, hi, epsabs=1e-13)[0] for lo, hi in ((-a, kink), (kink, a)))
    got = v.cross_flow_forces([0.0, sway, 0.0, 0.0, 0.0, yaw])
    assert got[1] == pytest.approx(Y, rel=2e-3) and got[5] == pytest.approx(N, rel=2e-3)


def test_cross_flow_and_fin_forces_only_dissipate():
    """Power of the strips -sum c |V_x|^3 <= 0; of the fins -k sum (P_yy v_i^2 + P_zz w_i^2) <= 0,
    with v_i, w_i the cross flow at fin i (the hull lift, off here, is not dissipative)."""
    v = FullVehicle(hull_lift_slope=0.0)
    rng = np.random.default_rng(5)
    for _ in range(30):
        nu = rng.normal(size=6)
        u, sway, heave, p, q, r = nu
        cross = v.cross_flow_forces(nu)
        expected = -sum(c * math.hypot(sway + x * r, heave - x * q) ** 3 for x, c in v.strips)
        assert np.dot(nu, cross) == pytest.approx(expected, rel=1e-10)
        k = 0.5 * FULL["rho"] * v.fin_area * v.fin_lift_slope * abs(u)
        fins = -k * sum(v.P_yy * (sway + r * x - p * z) ** 2 + v.P_zz * (heave + p * y - q * x) ** 2
                        for x, y, z in v.fin_positions)
        assert np.dot(nu, v.lift_forces(nu)) == pytest.approx(fins, rel=1e-10)
        assert fins <= 0.0


# -- the vehicle as a whole -------------------------------------------------------------------
def test_scalar_right_hand_side_equals_the_numpy_equations():
    v = FullVehicle(xb=0.01, zb=-0.02)
    rng = np.random.default_rng(12)
    for _ in range(50):
        x = rng.normal(size=12)
        x[4] = rng.uniform(-1.3, 1.3)
        tau, current = rng.normal(size=6), rng.normal(size=3)
        np.testing.assert_allclose(v._rhs(list(x), list(tau), list(current)), v.derivatives(x, tau, current),
                                   rtol=1e-12, atol=1e-12)


def test_uniform_current_is_galilean_invariant():
    current = np.array([0.3, -0.2, 0.1])
    tau = np.array([1.0, 0.2, 0.4, 0.02, -0.05, 0.1])
    eta0 = np.array([0.0, 0.0, 0.5, 0.2, -0.1, 0.7])
    nu0 = np.array([0.6, -0.1, 0.05, 0.3, -0.2, 0.4])
    initial = {f"{n}0": float(x) for n, x in zip(("x", "y", "z", "phi", "theta", "psi"), eta0)}
    still = FullVehicle(h_max=0.005, **initial, **{f"{n}0": float(x) for n, x in zip("uvwpqr", nu0)})
    R0 = np.array(marine.rotation_body_to_ned(*eta0[3:]))
    moving = nu0 + np.concatenate([R0.T @ current, np.zeros(3)])
    flowing = FullVehicle(h_max=0.005, **initial, **{f"{n}0": float(x) for n, x in zip("uvwpqr", moving)})
    for k in range(1, 5):
        still.step(0.5, tau)
        flowing.step(0.5, tau, current)
        assert np.allclose(flowing.eta[:3] - current * 0.5 * k, still.eta[:3], rtol=0, atol=1e-7)
        assert np.allclose(flowing.eta[3:], still.eta[3:], rtol=0, atol=1e-7)
        assert np.allclose(flowing.nu[3:], still.nu[3:], rtol=0, atol=1e-7)
    assert np.max(np.abs(still.nu - nu0)) > 1e-2


def test_hover_steady_states_are_the_paper_calibrations():
    """At u_r = 0 nothing this variant adds acts in pure heave or pure yaw, so the open-loop
    heave (Fig. 8) and yaw (Fig. 9) steady states are the default vehicle's: 3.1 cm/s, 37 deg/s."""
    fins = QuasiSteadyFins()
    heave = fins.body_forces(*fins.fin_forces([45.0] * 4, [0.180381094061] * 4, 0.0))
    v = FullVehicle(h_max=0.05)
    v.step(40.0, heave)
    assert v.nu[2] == pytest.approx(0.031, abs=5e-5)
    yaw = FullVehicle(h_max=0.02)
    kappa = np.array([0.4, 0.4, 0.0, 0.0])
    for _ in range(100):
        tau = fins.body_forces(*fins.fin_forces(np.zeros(4), kappa, yaw.outputs(np.zeros(6))["u_r"]))
        yaw.step(0.2, tau)
    assert math.degrees(yaw.nu[5]) == pytest.approx(37.0, abs=0.05)


def test_interface_is_the_default_vehicles():
    assert FullVehicleSlave.inputs == VehicleSlave.inputs
    assert FullVehicleSlave.outputs == VehicleSlave.outputs
    assert set(VehicleSlave.specs) < set(FullVehicleSlave.specs)


@pytest.mark.parametrize("name, value, message", [
    ("fin_stroke_amplitude", 100.0,
     r"parameter fin_stroke_amplitude = 100\.0 deg is out of range: it must be <= 90 deg"),
    ("fin_chord", 0.0, r"parameter fin_chord = 0\.0 m is out of range: it must be > 0 m"),
    ("Cd_cross", -0.1, r"parameter Cd_cross = -0\.1 is out of range: it must be >= 0"),
])
def test_bad_parameters_are_refused_by_name(name, value, message):
    with pytest.raises(ValueError, match=message):
        FullVehicle(**{name: value})


def test_every_new_parameter_has_a_unit_a_description_and_sources():
    for name, spec in SPECS.items():
        assert spec.description and set(spec.sources) == set(spec.values) == {"gen2", "gen1"}, name
        for source in spec.sources.values():
            assert source.startswith(("paper", "derived", "assumed", "calibrated")), f"{name}: {source}"
