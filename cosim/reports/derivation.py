"""How every derived and calibrated parameter value is obtained.

The Gen2 and Gen1 parameter sets in ``fmus/<block>/parameters.json`` are
written by this module (``uuv-cosim derive --write``) from three kinds of
inputs, kept apart below:

* ``PAPER``: numbers the paper states (each with its section or figure);
* ``ASSUMED``: choices the paper leaves open, each argued in ``docs/model.md``;
* calibration: closed-form solutions of the *open-loop* steady states
  (heave, yaw, surge) of each generation. Closed-loop runs are never used.

The hull is a prolate spheroid of length L and diameter D; added mass by
strip theory (Fossen 2011, sec. 6.4) except surge (Lamb's k1); cross-flow drag
by strip theory with one cross-flow drag coefficient. The full hydrodynamic
vehicle (variant ``6dof_full``, ``fmus/vehicle/parameters_6dof_full.json``) takes the same hull
with Lamb's three k-factors for its added mass, the same cross-flow coefficient
on the local cross flow, Hoerner's body lift and the fins' lift slope
(:func:`full_vehicle`).
"""
import json
import math
from dataclasses import dataclass
from pathlib import Path

import fmus
from fmus.fins.model import thrust_law_coefficients, zero_thrust_curvature

from ..catalog import PARAMETER_SETS
from .checkout import require_source_tree

# the parameter sets by the vehicle each holds: the paper's Gen2 (the default set) and Gen1
GEN2, GEN1 = PARAMETER_SETS
BLOCKS_DIR = Path(fmus.__file__).resolve().parent

PAPER = {
    "L_gen2": 1.01,                 # m, II.A
    "L_gen1": 0.41,                 # m, II.A
    "k_lift": -0.0038,              # N/deg, eq. 5
    "thrust_forward": 1.76,         # N, Fig. 5 (cycle average, forward gait 1.8 Hz)
    "thrust_balance": 0.7,          # N, III.B (each fin in the yaw test)
    "kappa_balance": 0.4,           # III.B "a reduction in fin curvature (60 %)": 1 - 0.6
    "Phi_heave": 45.0,              # deg, III.A / Fig. 8 / Fig. 14 (max heave rate)
    "K_z": 3.0,                     # deg/cm, eq. 7 / Fig. 10
    "K_psi": 5.0,                   # Fig. 11 (units lost; read as 1/rad, see docs/model.md)
    "heave_gen2": 0.031,            # m/s, Fig. 8 simulated
    "yaw_gen2": math.radians(37.0),  # rad/s, Fig. 9 simulated
    "surge_gen2": 1.2,              # m/s, Fig. 13
    "heave_gen1": 0.038,            # m/s, Fig. 14
    "yaw_gen1": math.radians(41.0),  # rad/s, Fig. 15
    "surge_gen1": 0.41,             # m/s, Fig. 13
}

ASSUMED = {
    "rho": 1000.0,                  # kg/m^3, fresh-water test tank
    "g": 9.81,                      # m/s^2
    "D_gen2": 0.17,                 # m, hull diameter (battery cylinder of a 1.01 m vehicle)
    "BG_fraction": 0.01 / 1.01,     # CG below CB by 1 cm on Gen2, scaled with length
    "Cd_axial": 0.2,                # streamlined hull with fin housings, on frontal area
    "x_fin_fraction": 0.30 / 1.01,  # fin centres of pressure at +-0.30 m on Gen2
    "y_fin_fraction": 0.15 / 1.01,  # and +-0.15 m from the centreline (hull radius + half a fin root)
    "h_max": 0.01,                  # s, RK4 substep (benchmarks/vehicle_substeps.py, docs/model.md)
    # the full hydrodynamic vehicle (6dof_full), argued in docs/model.md
    # body lift per rad on D^2 per unit slenderness L/D: Hoerner's 0.003 per deg (quoted for L/D 6.7-10,
    # extrapolated to Gen2's 5.9), Prestero 2001's c_ydb = (L/D) 0.003 * 180/pi
    "hull_lift_slope_per_slenderness": 0.003 * 180.0 / math.pi,
    # REMUS's body-lift centre of pressure (Prestero 2001: x_cp = -0.321 m in a frame 0.611 m aft of the
    # nose of its 1.333 m hull), from mid-length, per length: -0.199 L
    "x_hull_lift_fraction": (-0.321 - (0.611 - 1.333 / 2)) / 1.333,
    "fin_span_gen2": 0.13,          # m: root at the hull (radius 0.085 m), centre of pressure at half span, y = 0.15 m
    "fin_chord_gen2": 0.10,         # m: a broad, low-aspect-ratio pectoral fin (AR 1.3)
    "fin_stroke_amplitude": 45.0,   # deg: half the stroke of the flapping fin about its mean plane
}


NEAR_SPHERE_E_SQUARED = 1e-4   # below it Lamb's factors by their series (see Hull.lamb_coefficients)


@dataclass(frozen=True)
class Hull:
    """Prolate-spheroid hull of length L and diameter D (m) in water of density rho."""
    L: float
    D: float
    rho: float

    @property
    def a(self):
        return self.L / 2

    @property
    def b(self):
        return self.D / 2

    @property
    def volume(self):
        return math.pi / 6 * self.L * self.D ** 2

    def lamb_k1(self):
        """Lamb's axial added-mass coefficient of a prolate spheroid."""
        return self.lamb_coefficients()[0]

    def lamb_coefficients(self):
        """Lamb's added-mass coefficients (k1, k2, k') of the prolate spheroid: axial,
        transverse and rotational (Lamb 1932, sec. 373; Newman 1977, sec. 4.13). Near a sphere
        (eccentricity e < 0.01) the closed form cancels catastrophically; its series to e^2
        (k1 = 1/2 - 3 e^2 / 10, k2 = 1/2 + 3 e^2 / 20, k' = e^4 / 6) is exact there to 1e-9."""
        if self.D > self.L:
            raise ValueError(f"hull diameter D_hull = {self.D} m exceeds its length L_hull = {self.L} m: "
                             "Lamb's factors here are the prolate spheroid's (D <= L)")
        e_squared = 1 - (self.b / self.a) ** 2
        if e_squared < NEAR_SPHERE_E_SQUARED:
            return 0.5 - 0.3 * e_squared, 0.5 + 0.15 * e_squared, e_squared ** 2 / 6
        e = math.sqrt(e_squared)
        log_term = math.log((1 + e) / (1 - e))
        alpha0 = 2 * (1 - e ** 2) / e ** 3 * (0.5 * log_term - e)
        beta0 = 1 / e ** 2 - (1 - e ** 2) / (2 * e ** 3) * log_term
        rotational = e ** 4 * (beta0 - alpha0) / ((2 - e ** 2) * (2 * e ** 2 - (2 - e ** 2) * (beta0 - alpha0)))
        return alpha0 / (2 - alpha0), beta0 / (2 - beta0), rotational

    def strip_cross_added_mass(self):
        """int rho pi R(x)^2 dx (kg) and int x^2 rho pi R(x)^2 dx (kg m^2)."""
        return self.rho * self.volume, self.rho * math.pi * self.D ** 2 * self.L ** 3 / 120

    def cross_flow_integrals(self):
        """int 2R(x) dx (m^2, plan area) and int 2R(x)|x|^3 dx (m^5)."""
        return math.pi / 4 * self.L * self.D, self.D * self.L ** 4 / 60


def _calibrate_gen2(hull, heave, yaw, y_fin):
    """Gen2 on its own open-loop tests with the paper's fins: the cross-flow drag coefficient
    from the yaw test, then the fins' linear heave damping from the heave test."""
    rho = hull.rho
    plan_area, yaw_integral = hull.cross_flow_integrals()
    # yaw test (III.B): four fins of +-T_balance at y = +-y_fin balance N_rr r^2
    yaw_moment = 4 * PAPER["thrust_balance"] * y_fin
    Nrr = -yaw_moment / yaw ** 2
    Cd_cross = -Nrr / (0.5 * rho * yaw_integral)
    Zww = -0.5 * rho * Cd_cross * plan_area
    # heave test (III.A): 4 |k_lift| Phi = -Zw w - Zww w^2, Zw the fins' linear damping
    lift = 4 * abs(PAPER["k_lift"]) * PAPER["Phi_heave"]
    Zw = -(lift + Zww * heave ** 2) / heave
    return {"thrust_scale": 1.0, "k_lift": PAPER["k_lift"], "Nrr": Nrr, "Cd_cross": Cd_cross, "Zww": Zww, "Zw": Zw}


def _calibrate_similar(hull, heave, yaw, y_fin, s, reference):
    """A vehicle geometrically similar to Gen2 (Gen1): Gen2's cross-flow drag coefficient and
    fin damping per fin area (``reference``), then its own fins' thrust scale from the yaw test
    and lift from the heave test."""
    rho = hull.rho
    plan_area, yaw_integral = hull.cross_flow_integrals()
    Cd_cross = reference["Cd_cross"]
    Nrr = -0.5 * rho * Cd_cross * yaw_integral
    Zww = -0.5 * rho * Cd_cross * plan_area
    Zw = reference["Zw"] * s ** 2
    yaw_moment = -Nrr * yaw ** 2
    thrust_scale = yaw_moment / (4 * PAPER["thrust_balance"] * y_fin)
    lift = -(Zw * heave + Zww * heave ** 2)
    k_lift = -lift / (4 * PAPER["Phi_heave"])
    return {"thrust_scale": thrust_scale, "k_lift": k_lift, "Nrr": Nrr, "Cd_cross": Cd_cross, "Zww": Zww, "Zw": Zw}


def _vehicle_values(hull, calibrated, Xuu, x_fin, y_fin, assumed):
    """The vehicle block's values: the spheroid's mass properties, strip-theory added mass
    (Lamb's k1 in surge), the calibrated damping and the fins' damping at their arms."""
    m = hull.rho * hull.volume
    cross_mass, cross_inertia = hull.strip_cross_added_mass()
    Zw, Zww, Nrr = calibrated["Zw"], calibrated["Zww"], calibrated["Nrr"]
    per_fin_damping = Zw / 4
    return {
        "m": m, "volume": hull.volume, "rho": hull.rho, "g": assumed["g"],
        "Ix": 0.4 * m * hull.b ** 2, "Iy": 0.2 * m * (hull.a ** 2 + hull.b ** 2),
        "Iz": 0.2 * m * (hull.a ** 2 + hull.b ** 2),
        "xg": 0.0, "yg": 0.0, "zg": 0.0,
        "xb": 0.0, "yb": 0.0, "zb": -assumed["BG_fraction"] * hull.L,
        "Xudot": -hull.lamb_k1() * m, "Yvdot": -cross_mass, "Zwdot": -cross_mass,
        "Kpdot": 0.0, "Mqdot": -cross_inertia, "Nrdot": -cross_inertia,
        "Xu": 0.0, "Yv": 0.0, "Zw": Zw,
        "Kp": per_fin_damping * (4 * y_fin ** 2), "Mq": per_fin_damping * (4 * x_fin ** 2), "Nr": 0.0,
        "Xuu": Xuu, "Yvv": Zww, "Zww": Zww, "Kpp": 0.0, "Mqq": Nrr, "Nrr": Nrr,
        "h_max": assumed["h_max"],
    }


def _fin_values(fins, calibrated, Xuu, surge):
    """The fins block's values: positions, the calibrated lift and thrust-law anchors, and the
    thrust-flow slope calibrated to the maximum forward speed ``surge``."""
    thrust_scale = calibrated["thrust_scale"]
    thrust_forward = PAPER["thrust_forward"] * thrust_scale
    # surge (Fig. 13): 4 (T_fwd + slope U) = -Xuu U^2 at kappa = 1
    thrust_flow_slope = (-Xuu * surge ** 2 / 4 - thrust_forward) / surge
    return dict(fins, k_lift=calibrated["k_lift"], thrust_forward=thrust_forward, Phi_max=PAPER["Phi_heave"],
                thrust_reverse=-PAPER["thrust_balance"] * thrust_scale,
                thrust_balance=PAPER["thrust_balance"] * thrust_scale,
                kappa_balance=PAPER["kappa_balance"],
                thrust_flow_slope=thrust_flow_slope)


def _controller_values(fin_params, surge):
    """The controller's derived values: the hover curvature (the thrust law's zero), the turn
    saturation, the speed feed-forward's full speed and K_z in deg/m."""
    coefficients = thrust_law_coefficients(fin_params["thrust_reverse"], fin_params["thrust_balance"],
                                           fin_params["kappa_balance"], fin_params["thrust_forward"])
    kappa_hover = zero_thrust_curvature(*coefficients)
    return {"kappa_hover": kappa_hover, "Phi_max": PAPER["Phi_heave"],
            "kappa_turn": PAPER["kappa_balance"] - kappa_hover,
            "u_max": surge,
            "K_z": PAPER["K_z"] * 100.0}


def _generation(L, heave, yaw, surge, reference=None, assumed=ASSUMED):
    """Every block's parameter values for one vehicle of length L, calibrated to
    its open-loop heave, yaw and surge steady states (m/s, rad/s, m/s).

    ``reference`` is the Gen2 calibration (``Cd_cross``, ``Zw``): Gen1 takes its cross-flow drag
    coefficient and scales its fin damping with fin area (assumed geometric
    similarity), then calibrates the fin forces of its own smaller fins.
    ``assumed`` replaces ``ASSUMED`` (the paper's report varies it to show what
    each assumption does to the predictions).
    """
    s = L / PAPER["L_gen2"]
    hull = Hull(L=L, D=assumed["D_gen2"] * s, rho=assumed["rho"])
    x_fin, y_fin = assumed["x_fin_fraction"] * L, assumed["y_fin_fraction"] * L
    fins = {"x_F": x_fin, "x_B": -x_fin, "y_L": -y_fin, "y_R": y_fin, "z_P": 0.0}
    if reference is None:
        calibrated = _calibrate_gen2(hull, heave, yaw, y_fin)
    else:
        calibrated = _calibrate_similar(hull, heave, yaw, y_fin, s, reference)
    Xuu = -0.5 * hull.rho * assumed["Cd_axial"] * math.pi / 4 * hull.D ** 2
    fin_params = _fin_values(fins, calibrated, Xuu, surge)
    return {"vehicle": _vehicle_values(hull, calibrated, Xuu, x_fin, y_fin, assumed), "fins": fin_params,
            "controller": _controller_values(fin_params, surge),
            "vehicle_full": full_vehicle(hull, s, calibrated["Cd_cross"], fins),
            "calibration": {name: calibrated[name] for name in ("Cd_cross", "Zw", "thrust_scale")}}


def full_vehicle(hull, s, Cd_cross, fins):
    """The values of ``fmus/vehicle/parameters_6dof_full.json`` (variant 6dof_full) for one generation:
    the hull's added mass by Lamb's k-factors (no strip theory), the full added-mass
    Coriolis matrix, the cross-flow drag by strips of the local cross flow with the
    default vehicle's calibrated coefficient (so the diagonal quadratic terms go to 0,
    they are inside the strip integral), Hoerner's body lift and the fins' geometry.
    ``s`` is the length ratio to Gen2 (geometric similarity)."""
    m = hull.rho * hull.volume
    _, k2, k_rotational = hull.lamb_coefficients()
    inertia = 0.2 * m * (hull.a ** 2 + hull.b ** 2)   # of the displaced water about a transverse axis
    # Xudot is the block's, already Lamb's k1 m
    return {
        "Yvdot": -k2 * m, "Zwdot": -k2 * m,
        "Mqdot": -k_rotational * inertia, "Nrdot": -k_rotational * inertia,
        "munk_factor": 1.0,
        "Yvv": 0.0, "Zww": 0.0, "Mqq": 0.0, "Nrr": 0.0,
        "L_hull": hull.L, "D_hull": hull.D, "Cd_cross": Cd_cross,
        "hull_lift_slope": ASSUMED["hull_lift_slope_per_slenderness"] * hull.L / hull.D,
        "x_hull_lift": ASSUMED["x_hull_lift_fraction"] * hull.L,
        "x_F": fins["x_F"], "x_B": fins["x_B"], "y_L": fins["y_L"], "y_R": fins["y_R"], "z_P": fins["z_P"],
        "fin_span": ASSUMED["fin_span_gen2"] * s, "fin_chord": ASSUMED["fin_chord_gen2"] * s,
        "fin_stroke_amplitude": ASSUMED["fin_stroke_amplitude"],
    }


def derive_all(assumed=None):
    """{set: {block: {parameter: value}}} for both parameter sets, ``GEN2`` and ``GEN1``.

    assumed  {name: value} replacing some of ``ASSUMED`` (e.g. {"D_gen2": 0.12});
             None: the parameter files' assumptions
    """
    unknown = set(assumed or ()) - set(ASSUMED)
    if unknown:
        raise ValueError(f"unknown assumption(s) {', '.join(sorted(unknown))}; known: {', '.join(ASSUMED)}")
    choice = dict(ASSUMED, **(assumed or {}))
    gen2 = _generation(PAPER["L_gen2"], PAPER["heave_gen2"], PAPER["yaw_gen2"], PAPER["surge_gen2"],
                       assumed=choice)
    gen1 = _generation(PAPER["L_gen1"], PAPER["heave_gen1"], PAPER["yaw_gen1"], PAPER["surge_gen1"],
                       reference=gen2["calibration"], assumed=choice)
    return {GEN2: gen2, GEN1: gen1}


# which derived values go to which file: the blocks' parameter files and the full vehicle's
DERIVED_FILES = (("vehicle", "vehicle/parameters.json"), ("fins", "fins/parameters.json"),
                 ("controller", "controller/parameters.json"), ("vehicle_full", "vehicle/parameters_6dof_full.json"))


def differences(derived=None, rel_tol=1e-9):
    """Parameter-file values that differ from the derivation: [(file, name, set, file value, derived)]."""
    derived = derived or derive_all()
    found = []
    for block, file in DERIVED_FILES:
        path = BLOCKS_DIR / file
        document = json.loads(path.read_text(encoding="utf-8"))
        for set_name, blocks in derived.items():
            for name, value in blocks[block].items():
                current = document["parameters"][name]["values"].get(set_name)
                if current is None or not math.isclose(current, value, rel_tol=rel_tol, abs_tol=1e-15):
                    found.append((str(path), name, set_name, current, value))
    return found


def write(derived=None):
    """Write the derived values into the parameter files (metadata untouched)."""
    require_source_tree("uuv-cosim derive --write")
    derived = derived or derive_all()
    for block, file in DERIVED_FILES:
        path = BLOCKS_DIR / file
        document = json.loads(path.read_text(encoding="utf-8"))
        for set_name, blocks in derived.items():
            for name, value in blocks[block].items():
                document["parameters"][name]["values"][set_name] = value
        path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
