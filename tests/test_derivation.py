"""The derivation (cosim/reports/derivation.py) and the parameter files it writes, against
values obtained here another way.

Every expected value is computed in this file without calling the formula it
checks: hull integrals by numerical quadrature over the spheroid's radius
profile R(x), Lamb's coefficients from the integrals of his potential (and
against his published table), the fins' damping moments by summing forces at
the fins' centres of pressure. The parameter files must hold what these give,
so a wrong formula in the derivation fails here even after
``uuv-cosim derive --write`` has copied it into the files.
"""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from cosim.reports import derivation
from cosim.reports.derivation import ASSUMED, PAPER, derive_all, differences
from fmus.fins.model import SPECS as FIN_SPECS
from fmus.vehicle.model import SPECS as VEHICLE_SPECS
from fmus.vehicle.model import Vehicle

SETS = ("gen2", "gen1")
QUAD = dict(epsabs=0.0, epsrel=1e-12, limit=200)

# Lamb (1918), "The inertia-coefficients of an ellipsoid moving in fluid", R&M 623:
# length/breadth c/a -> (k1 axial, k2 transverse, k' rotational). The table is rounded
# to 3 decimals and was computed by hand, so it is matched to 3e-3.
LAMB_TABLE = {
    1.00: (0.500, 0.500, 0.000),
    1.50: (0.305, 0.621, 0.094),
    2.00: (0.209, 0.702, 0.240),
    2.51: (0.156, 0.763, 0.367),
    2.99: (0.122, 0.803, 0.465),
    3.99: (0.082, 0.860, 0.608),
    4.99: (0.059, 0.895, 0.701),
    6.01: (0.045, 0.918, 0.764),
    6.97: (0.036, 0.933, 0.805),
    8.01: (0.029, 0.945, 0.840),
    9.02: (0.024, 0.954, 0.865),
    9.97: (0.021, 0.960, 0.883),
}


def hull_of(set_name):
    """(L, D, rho) of a set: the paper's length, the assumed Gen2 diameter scaled with length."""
    L = PAPER[f"L_{set_name}"]
    return L, ASSUMED["D_gen2"] * L / PAPER["L_gen2"], ASSUMED["rho"]


def values(specs, set_name):
    return {name: spec.values[set_name] for name, spec in specs.items()}


def integral_over_hull(L, D, f):
    """int_{-L/2}^{L/2} f(x, R(x)) dx, R(x) = (D/2) sqrt(1 - (2x/L)^2) the spheroid's radius."""
    radius = lambda x: 0.5 * D * math.sqrt(max(0.0, 1.0 - (2.0 * x / L) ** 2))
    return quad(lambda x: f(x, radius(x)), -L / 2, L / 2, **QUAD)[0]


def lamb_potential_integrals(a, b):
    """alpha0, beta0 of a spheroid with semi-axes a (along x), b, b, from their definition
    alpha0 = a b^2 int_0^inf dl / ((a^2 + l)^(3/2) (b^2 + l)),
    beta0  = a b^2 int_0^inf dl / ((a^2 + l)^(1/2) (b^2 + l)^2)   (Lamb, Hydrodynamics, sec. 114)."""
    alpha = a * b * b * quad(lambda lam: 1.0 / ((a * a + lam) ** 1.5 * (b * b + lam)), 0, math.inf, **QUAD)[0]
    beta = a * b * b * quad(lambda lam: 1.0 / ((a * a + lam) ** 0.5 * (b * b + lam) ** 2), 0, math.inf, **QUAD)[0]
    return alpha, beta


def lamb_coefficients(a, b):
    """(k1, k2, k') of the spheroid (Lamb, Hydrodynamics, sec. 373)."""
    alpha, beta = lamb_potential_integrals(a, b)
    k1 = alpha / (2.0 - alpha)
    k2 = beta / (2.0 - beta)
    k_rot = ((b * b - a * a) ** 2 * (alpha - beta)
             / ((2.0 * (b * b - a * a) + (b * b + a * a) * (beta - alpha)) * (a * a + b * b)))
    return k1, k2, k_rot


# -- the parameter files are the derivation's output ------------------------------------
def test_parameter_files_match_the_derivation():
    assert differences() == []


def test_gen2_cross_flow_coefficient_is_physical():
    # the yaw-test calibration lands where a ~1 m spheroid's cross-flow drag should (modelling notes: ~0.7)
    assert 0.5 < derive_all()["gen2"]["calibration"]["Cd_cross"] < 1.2


def test_unknown_assumption_is_refused():
    with pytest.raises(ValueError, match="unknown assumption.*D_gen3"):
        derive_all({"D_gen3": 0.2})


def test_changed_assumption_changes_only_what_depends_on_it():
    nominal, thin = derive_all(), derive_all({"D_gen2": 0.12})
    assert thin["gen2"]["vehicle"]["m"] == pytest.approx(nominal["gen2"]["vehicle"]["m"] * (0.12 / 0.17) ** 2,
                                                         rel=1e-12)
    assert thin["gen2"]["fins"]["x_F"] == nominal["gen2"]["fins"]["x_F"]
    assert derive_all() == nominal          # the module's assumptions are untouched


# -- Lamb's coefficients -------------------------------------------------------------------
@pytest.mark.parametrize("ratio", sorted(LAMB_TABLE))
def test_lamb_coefficients_from_the_potential_match_lambs_table(ratio):
    if ratio == 1.0:
        k1, k2, k_rot = 0.5, 0.5, 0.0          # sphere: alpha0 = beta0 = 2/3, no rotational added inertia
        alpha, beta = lamb_potential_integrals(1.0, 1.0)
        assert alpha == pytest.approx(2 / 3, rel=1e-10) and beta == pytest.approx(2 / 3, rel=1e-10)
    else:
        k1, k2, k_rot = lamb_coefficients(ratio, 1.0)
    expected = LAMB_TABLE[ratio]
    assert (k1, k2, k_rot) == pytest.approx(expected, abs=3e-3)


@pytest.mark.parametrize("set_name", SETS)
def test_surge_added_mass_is_lambs_k1(set_name):
    L, D, rho = hull_of(set_name)
    k1, k2, _ = lamb_coefficients(L / 2, D / 2)
    v = values(VEHICLE_SPECS, set_name)
    assert -v["Xudot"] / v["m"] == pytest.approx(k1, rel=1e-9)
    # the Gen2 hull, L/D = 5.94, sits between Lamb's 4.99 and 6.01 columns
    if set_name == "gen2":
        assert LAMB_TABLE[6.01][0] < k1 < LAMB_TABLE[4.99][0]
        assert LAMB_TABLE[4.99][1] < k2 < LAMB_TABLE[6.01][1]
    # the model card's k2, quoted to compare strip theory with Lamb
    assert derivation.Hull(L=L, D=D, rho=rho).lamb_coefficients()[1] == pytest.approx(k2, rel=1e-9)
    assert derivation.Hull(L=L, D=D, rho=rho).lamb_k1() == pytest.approx(k1, rel=1e-9)


# -- hull volume and rigid-body inertia ----------------------------------------------------------
@pytest.mark.parametrize("set_name", SETS)
def test_volume_and_mass_of_the_spheroid(set_name):
    L, D, rho = hull_of(set_name)
    v = values(VEHICLE_SPECS, set_name)
    volume = integral_over_hull(L, D, lambda x, R: math.pi * R * R)
    assert volume == pytest.approx(4 / 3 * math.pi * (L / 2) * (D / 2) ** 2, rel=1e-10)
    assert v["volume"] == pytest.approx(volume, rel=1e-10)
    assert v["m"] == pytest.approx(rho * volume, rel=1e-10)        # neutrally buoyant
    assert v["rho"] == rho


@pytest.mark.parametrize("set_name", SETS)
def test_inertia_of_a_uniform_spheroid(set_name):
    """Discs of radius R(x): dIx = rho pi R^4 / 2 dx, dIy = dIz = rho pi R^2 (R^2 / 4 + x^2) dx."""
    L, D, rho = hull_of(set_name)
    v = values(VEHICLE_SPECS, set_name)
    Ix = integral_over_hull(L, D, lambda x, R: rho * math.pi * R ** 4 / 2)
    Iy = integral_over_hull(L, D, lambda x, R: rho * math.pi * R * R * (R * R / 4 + x * x))
    assert v["Ix"] == pytest.approx(Ix, rel=1e-10)
    assert v["Iy"] == pytest.approx(Iy, rel=1e-10)
    assert v["Iz"] == pytest.approx(Iy, rel=1e-10)
    # and the textbook closed forms, 2/5 m b^2 and m (a^2 + b^2) / 5
    assert Ix == pytest.approx(0.4 * v["m"] * (D / 2) ** 2, rel=1e-10)
    assert Iy == pytest.approx(0.2 * v["m"] * ((L / 2) ** 2 + (D / 2) ** 2), rel=1e-10)


# -- added mass and damping by strip theory -------------------------------------------------------
@pytest.mark.parametrize("set_name", SETS)
def test_strip_theory_added_mass(set_name):
    """A circular section carries rho pi R^2 of added mass across it (Fossen 2011, sec. 6.4)."""
    L, D, rho = hull_of(set_name)
    v = values(VEHICLE_SPECS, set_name)
    cross = integral_over_hull(L, D, lambda x, R: rho * math.pi * R * R)
    cross_inertia = integral_over_hull(L, D, lambda x, R: rho * math.pi * R * R * x * x)
    assert -v["Yvdot"] == pytest.approx(cross, rel=1e-10)
    assert -v["Zwdot"] == pytest.approx(cross, rel=1e-10)
    assert -v["Mqdot"] == pytest.approx(cross_inertia, rel=1e-10)
    assert -v["Nrdot"] == pytest.approx(cross_inertia, rel=1e-10)
    assert v["Kpdot"] == 0.0                               # a round section has none in roll
    # strip theory over-predicts Lamb's exact values (no end effects), by a few per cent here
    k1, k2, k_rot = lamb_coefficients(L / 2, D / 2)
    assert 1.0 < cross / (k2 * v["m"]) < 1.12
    assert 1.0 < cross_inertia / (k_rot * v["Iy"]) < 1.35


@pytest.mark.parametrize("set_name", SETS)
def test_cross_flow_drag_is_one_coefficient_over_the_hull(set_name):
    """Yvv = Zww = -1/2 rho C int 2R dx, Mqq = Nrr = -1/2 rho C int 2R |x|^3 dx, one C for all."""
    L, D, rho = hull_of(set_name)
    v = values(VEHICLE_SPECS, set_name)
    plan = integral_over_hull(L, D, lambda x, R: 2 * R)
    moment = integral_over_hull(L, D, lambda x, R: 2 * R * abs(x) ** 3)
    coefficient = -v["Zww"] / (0.5 * rho * plan)
    assert -v["Yvv"] / (0.5 * rho * plan) == pytest.approx(coefficient, rel=1e-10)
    assert -v["Nrr"] / (0.5 * rho * moment) == pytest.approx(coefficient, rel=1e-10)
    assert -v["Mqq"] / (0.5 * rho * moment) == pytest.approx(coefficient, rel=1e-10)
    assert coefficient == pytest.approx(derive_all()["gen2"]["calibration"]["Cd_cross"], rel=1e-10)
    # axial drag on the frontal area with the assumed coefficient
    assert -v["Xuu"] == pytest.approx(0.5 * rho * ASSUMED["Cd_axial"] * math.pi * D * D / 4, rel=1e-12)


@pytest.mark.parametrize("set_name", SETS)
def test_fin_linear_damping_acts_at_the_fins_centres_of_pressure(set_name):
    """Each fin damps the heave velocity of its own centre of pressure, w + p y_i - q x_i,
    with a quarter of Zw; summing the forces and their moments about the origin gives
    the vehicle's linear heave, roll and pitch damping (and no cross-coupling)."""
    v, f = values(VEHICLE_SPECS, set_name), values(FIN_SPECS, set_name)
    positions = [(f["x_F"], f["y_L"]), (f["x_B"], f["y_L"]), (f["x_F"], f["y_R"]), (f["x_B"], f["y_R"])]
    per_fin = v["Zw"] / 4
    damping = np.zeros((3, 3))          # rows Z, K, M; columns w, p, q
    for column, (w, p, q) in enumerate(np.eye(3)):
        for x, y in positions:
            Fz = per_fin * (w + p * y - q * x)
            damping[:, column] += [Fz, y * Fz, -x * Fz]   # (r x F)_x = y Fz, (r x F)_y = -x Fz (z = 0)
    assert np.allclose(damping, np.diag([v["Zw"], v["Kp"], v["Mq"]]), rtol=1e-12, atol=1e-15)
    assert v["Kp"] < 0 and v["Mq"] < 0


# -- the set as a whole ----------------------------------------------------------------------------
@pytest.mark.parametrize("set_name", SETS)
def test_hydrostatics_of_the_set(set_name):
    v = Vehicle(parameter_set=set_name)
    p = v.params
    assert v.B == pytest.approx(v.W, rel=1e-12)                   # mass equals buoyancy
    assert (p["xg"], p["yg"], p["zg"]) == (0.0, 0.0, 0.0)         # body origin at the CG
    assert (p["xb"], p["yb"]) == (0.0, 0.0)                       # CB straight above it
    BG = 0.01 * PAPER[f"L_{set_name}"] / PAPER["L_gen2"]          # 1 cm on Gen2, scaled with length
    assert p["zg"] - p["zb"] == pytest.approx(BG, rel=1e-12)


@pytest.mark.parametrize("set_name", SETS)
def test_mass_matrix_of_the_vehicle(set_name):
    """The vehicle's M is diag(m (1 + k1), 2 m, 2 m, Ix, Iy + I_a, Iz + I_a) for a neutrally buoyant
    uniform spheroid with strip-theory added mass (the displaced mass, m, across the hull)."""
    L, D, rho = hull_of(set_name)
    a, b = L / 2, D / 2
    m = rho * 4 / 3 * math.pi * a * b * b
    k1, _, _ = lamb_coefficients(a, b)
    Iy = m * (a * a + b * b) / 5
    added_inertia = m * L * L / 20          # int x^2 rho pi R^2 dx = rho pi b^2 (4/15) a^3 = m a^2 / 5
    expected = np.diag([m * (1 + k1), 2 * m, 2 * m, 0.4 * m * b * b, Iy + added_inertia, Iy + added_inertia])
    M = Vehicle(parameter_set=set_name).M
    assert np.allclose(M, expected, rtol=1e-10, atol=0)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_gen1_is_gen2_scaled_geometrically():
    """Lengths scale with s = L1/L2, masses with s^3, inertias with s^5."""
    g2, g1 = values(VEHICLE_SPECS, "gen2"), values(VEHICLE_SPECS, "gen1")
    s = PAPER["L_gen1"] / PAPER["L_gen2"]
    for name, power in (("m", 3), ("volume", 3), ("Xudot", 3), ("Yvdot", 3), ("Zwdot", 3), ("Ix", 5),
                        ("Iy", 5), ("Iz", 5), ("Mqdot", 5), ("Nrdot", 5), ("zb", 1),
                        ("Zww", 2), ("Yvv", 2), ("Xuu", 2), ("Mqq", 5), ("Nrr", 5)):
        assert g1[name] == pytest.approx(g2[name] * s ** power, rel=1e-10), name
    f2, f1 = values(FIN_SPECS, "gen2"), values(FIN_SPECS, "gen1")
    for name in ("x_F", "x_B", "y_L", "y_R"):
        assert f1[name] == pytest.approx(f2[name] * s, rel=1e-12), name
