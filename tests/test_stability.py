"""The linear-stability report (cosim/reports/stability.py): its eigenvalues against hand-derived
linear models of the two vehicle variants in steady surge."""
import math

import numpy as np
import pytest

from cosim.reports import stability, stability_report
from fmus.vehicle.model import Vehicle
from fmus.vehicle.model_6dof_full import FullVehicle

DEFAULT = Vehicle().params


def kinds(found, kind):
    return np.array(sorted((m.value for m in found if m.kind == kind), key=lambda z: (z.real, z.imag)))


def test_trim_is_a_pure_surge_force_against_the_drag():
    for U in (0.0, 0.7, 1.2):
        state, tau = stability.trim(FullVehicle(), U)
        assert tau[0] == pytest.approx(-DEFAULT["Xuu"] * U * U, rel=1e-12, abs=1e-15)
        assert np.all(np.abs(tau[1:]) <= 1e-12) and state[6] == U


def test_default_vehicle_at_rest_has_the_closed_form_modes():
    """Heave w' = Zw w / (m - Zwdot); pitch (Iy - Mqdot) s^2 - Mq s + BG W = 0; roll likewise;
    surge and sway-yaw: no linear damping at rest, so zero roots."""
    p = DEFAULT
    found = stability.modes(stability.jacobian(Vehicle(), 0.0))
    BGW = -p["zb"] * p["m"] * p["g"]
    pitch = np.roots([p["Iy"] - p["Mqdot"], -p["Mq"], BGW])
    roll = np.roots([p["Ix"] - p["Kpdot"], -p["Kp"], BGW])
    heave = p["Zw"] / (p["m"] - p["Zwdot"])
    expected = sorted(np.append(pitch, heave), key=lambda z: (z.real, z.imag))
    np.testing.assert_allclose(kinds(found, "heave-pitch"), expected, rtol=1e-6)
    np.testing.assert_allclose(kinds(found, "roll"), sorted(roll, key=lambda z: (z.real, z.imag)), rtol=1e-6)
    np.testing.assert_allclose(kinds(found, "surge"), [0.0], atol=1e-9)
    np.testing.assert_allclose(kinds(found, "sway-yaw"), [0.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("U", [0.3, 1.2])
def test_default_vehicle_is_neutral_in_sway_yaw_and_damped_in_surge(U):
    found = stability.modes(stability.jacobian(Vehicle(), U))
    np.testing.assert_allclose(kinds(found, "sway-yaw"), [0.0, 0.0], atol=1e-7)
    # surge: (m - Xudot) u' = -2 |Xuu| U u
    np.testing.assert_allclose(kinds(found, "surge"), [2 * DEFAULT["Xuu"] * U / (DEFAULT["m"] - DEFAULT["Xudot"])],
                               rtol=1e-6)


def test_full_vehicle_at_rest_is_the_default_with_lambs_added_mass():
    """At U = 0 every force the full variant adds is zero to first order (the lift goes with |u|,
    the strips with the square of the cross flow, Munk with u): the eigenvalues are the default
    vehicle's with the full variant's added mass."""
    full = FullVehicle()
    lamb = {n: full.params[n] for n in ("Yvdot", "Zwdot", "Mqdot", "Nrdot")}
    a = stability.modes(stability.jacobian(full, 0.0))
    b = stability.modes(stability.jacobian(Vehicle(**lamb), 0.0))
    for kind in stability.MODES:
        np.testing.assert_allclose(kinds(a, kind), kinds(b, kind), rtol=1e-7, atol=1e-9)


def published_hull_lift_slope(L, D):
    """Prestero 2001 eq. for REMUS after Hoerner: c_ydb = (L/D) 0.003 per deg, per rad (on D^2)."""
    return L / D * 0.003 * 180.0 / math.pi


def published_x_hull_lift(L):
    """REMUS's body-lift centre of pressure, Prestero 2001: x_cp = -0.321 m in a frame 0.611 m aft
    of the nose of the 1.333 m hull, from mid-length, scaled to the length L."""
    remus_length, origin_aft_of_nose, x_cp = 1.333, 0.611, -0.321
    mid_length_in_that_frame = origin_aft_of_nose - remus_length / 2   # x is positive forward
    return (x_cp - mid_length_in_that_frame) / remus_length * L


@pytest.mark.parametrize("U", [0.2, 0.8, 1.2])
def test_full_vehicle_sway_yaw_roots_are_the_hand_derived_ones(U):
    """The (v, r) subsystem linearised by hand: Y_v from the hull lift and the fins' side
    projection, Y_r = -(m - Xudot) U from C_RB and C_A, N_v = (Yvdot - Xudot) U (Munk) - x_cp c U
    (hull lift aft), N_r = -4 k P_yy x_fin^2 U (the fins at +-x_fin); the strips are quadratic."""
    v = FullVehicle()
    p = v.params
    c = 0.5 * p["rho"] * p["D_hull"] ** 2 * published_hull_lift_slope(p["L_hull"], p["D_hull"])
    k = 0.5 * p["rho"] * v.fin_area * v.fin_lift_slope
    Y_v = -c * U - 4 * k * v.P_yy * U
    Y_r = -(p["m"] - p["Xudot"]) * U
    N_v = (p["Yvdot"] - p["Xudot"]) * U - published_x_hull_lift(p["L_hull"]) * c * U
    N_r = -4 * k * v.P_yy * p["x_F"] ** 2 * U
    m_v, I_r = p["m"] - p["Yvdot"], p["Iz"] - p["Nrdot"]
    expected = np.linalg.eigvals(np.array([[Y_v / m_v, Y_r / m_v], [N_v / I_r, N_r / I_r]]))
    found = stability.modes(stability.jacobian(v, U))
    np.testing.assert_allclose(kinds(found, "sway-yaw"), sorted(expected, key=lambda z: (z.real, z.imag)), rtol=1e-6)
    # a saddle: one root grows, at the same rate per metre travelled at every speed (every term is
    # linear in U); 0.775 per metre is this matrix's at Gen2's values, recorded to see it move
    assert kinds(found, "sway-yaw")[-1].real / U == pytest.approx(0.775, abs=0.001)


@pytest.mark.parametrize("u", [-1.2, -0.3, 0.05, 0.8])
@pytest.mark.parametrize("v", [-0.4, -0.01, 0.02, 0.3])
def test_hull_lift_yaw_moment_opposes_the_munk_moment(u, v):
    """The body lift acts aft of the CG, so its yaw moment turns the nose back into the flow, against
    the Munk moment N = -(Xudot - Yvdot) u v that turns it out (fins without side projection here)."""
    vehicle = FullVehicle(fin_stroke_amplitude=0.0)
    p = vehicle.params
    munk = -(p["Xudot"] - p["Yvdot"]) * u * v
    lift_yaw = vehicle.lift_forces((u, v, 0.0, 0.0, 0.0, 0.0))[5]
    assert munk * lift_yaw < 0
    assert p["x_hull_lift"] == pytest.approx(published_x_hull_lift(p["L_hull"]), rel=1e-12)


def test_the_munk_moment_alone_diverges_at_about_2_2_U_in_sway_yaw():
    """The issue's check: the default vehicle with the full C_A (strip-theory added mass, no lift)."""
    for U in (0.5, 1.2):
        found = stability.modes(stability.jacobian(Vehicle(munk_factor=1.0), U))
        assert kinds(found, "sway-yaw")[-1].real / U == pytest.approx(2.2, abs=0.05)


def test_full_vehicle_is_stable_in_pitch_and_roll_at_every_speed():
    results = stability.analyse(variants=("6dof_full",))
    for U, found in results["6dof_full"]:
        assert stability.largest_real_part(found, "heave-pitch") < 0
        assert stability.largest_real_part(found, "roll") < 0


def test_wider_strokes_stabilise_sway_yaw():
    """The fins' side projection P_yy = (1 - J0(2 Phi_amp)) / 2 is the only sway-yaw damping
    that grows with the stroke: at 45 deg it is not enough, at 70 deg it is."""
    growth = {amplitude: kinds(stability.modes(stability.jacobian(FullVehicle(fin_stroke_amplitude=amplitude), 1.0)),
                               "sway-yaw")[-1].real for amplitude in (45.0, 70.0)}
    assert growth[45.0] > 0.5 and growth[70.0] < 0


def test_report_files_and_findings(tmp_path):
    results = stability.analyse(speeds=np.array([0.0, 0.6, 1.2]))
    runs = [stability_report.SurgeRun("6dof", 1e-3, math.nan, 1.2, 0.0),
            stability_report.SurgeRun("6dof_full", 1e-3, 8.2, 0.9, -29.2)]
    path = stability_report.report(results, tmp_path, runs)
    text = path.read_text(encoding="utf-8")
    assert (tmp_path / "stability.png").stat().st_size > 10_000
    rows = (tmp_path / "stability.csv").read_text(encoding="utf-8").splitlines()
    assert rows[0] == "variant,speed_m_per_s,mode,real_1_per_s,imag_1_per_s" and len(rows) == 1 + 2 * 3 * 8
    assert "`6dof`: surge stable for U > 0, neutral at 0 m/s; heave-pitch stable at every speed; " \
           "sway-yaw neutral at every speed" in text
    assert "`6dof_full`:" in text and "sway-yaw unstable at every speed U > 0 with Re lambda = 0.775 U" in text
    assert "| `6dof_full` | 1 mm/s | 8.20 s | 0.900 m/s | -29.20 deg/s |" in text


def test_the_stability_command_runs_the_perturbed_surge_through_the_fmus(tmp_path, capsys):
    from cosim.cli.main import main
    assert main(["stability", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "| `6dof` | 1 mm/s | never | 1.200 m/s | +0.00 deg/s |" in printed
    full = next(line for line in printed.splitlines() if line.startswith("| `6dof_full`"))
    departs = float(full.split(" | ")[2].split()[0])
    assert 3.0 < departs < 20.0          # heading beyond 10 deg within seconds: the divergence is real
    assert (tmp_path / "stability.md").is_file()
