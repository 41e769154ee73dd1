"""Every number the model card quotes, computed: nothing here is Markdown.

The numbers come from the derivation (:mod:`cosim.reports.derivation`), the block
models (``fmus/<block>/model.py`` and the variants' modules) and the linear
stability analysis (:mod:`cosim.reports.stability`). Each ``*_numbers`` function
returns ``{placeholder: text}`` for the templates ``modelcard_text/*.md``, each
number written as the prose quotes it (:func:`quoted`); the renderer,
:mod:`cosim.reports.modelcard`, only places them. The calibrations the card's
table lists (``CALIBRATIONS``) and the open-loop steady states that check them
are here too.
"""
import math
from dataclasses import dataclass

from fmus.controller.model import SPECS as CONTROLLER
from fmus.fins.model import QuasiSteadyFins, thrust_law_coefficients, zero_thrust_curvature
from fmus.sensors.model import SPECS as SENSORS
from fmus.sensors.model_realistic import SPECS as REALISTIC
from fmus.vehicle.model import SPECS as VEHICLE
from fmus.vehicle.model import Vehicle
from fmus.vehicle.model_6dof_full import FullVehicle, low_aspect_ratio_lift_slope

from . import derivation, stability
from .derivation import GEN1, GEN2

NOT_DEFINED = "n/a"          # a ratio whose reference is 0
STANDARD_GRAVITY = 9.80665  # the data sheets' "g" (mg/LSB), not the vehicle's g


def quoted(value, digits=3):
    """A real number as the card writes it: ``digits`` significant digits, no negative zero."""
    text = f"{float(value):.{digits}g}"
    return "0" if text in ("-0", "0") else text


def percent_of(part, whole):
    """100 part / whole as the card quotes it; "n/a" where the whole is 0 (e.g. no Munk moment
    on a sphere, k1 = k2)."""
    return quoted(100 * part / whole, 2) if whole else NOT_DEFINED


def percent_more(value, reference):
    """By how many % ``value`` exceeds ``reference``; "n/a" where the reference is 0."""
    return quoted(100 * (value / reference - 1), 2) if reference else NOT_DEFINED


def positive_root(a, b, c):
    """The positive root x of a x^2 + b x = c (a, b >= 0, c > 0)."""
    if a == 0:
        return c / b
    return (-b + math.sqrt(b * b + 4 * a * c)) / (2 * a)


# --------------------------------------------------------------------------
# calibration: which parameter is solved for which open-loop steady state
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Calibration:
    """Parameters of one set solved in closed form for one open-loop steady state."""
    block: str
    names: tuple
    set_name: str
    run: str
    target: str        # key in derivation.PAPER
    steady: str        # key of open_loop_steady_states
    how: str


CALIBRATIONS = (
    Calibration("vehicle", ("Nrr",), GEN2, "Gen2 open-loop yaw, Fig. 9 (simulated): left fins forward gait at "
                "reduced curvature, right fins reverse gait", "yaw_gen2", "yaw",
                "the cross-flow drag coefficient C_dc; Yvv, Zww, Mqq follow from it (derived)"),
    Calibration("vehicle", ("Zw",), GEN2, "Gen2 open-loop heave, Fig. 8 (simulated): Phi_bias = 45 deg on all fins",
                "heave_gen2", "heave", "the fins' linear heave damping, after Zww; Kp, Mq follow from it (derived)"),
    Calibration("fins", ("thrust_flow_slope",), GEN2, "Gen2 maximum forward speed, Fig. 13: kappa = 1 on all fins",
                "surge_gen2", "surge", "with Xuu fixed by the assumed axial drag coefficient"),
    Calibration("fins", ("thrust_forward", "thrust_reverse", "thrust_balance"), GEN1,
                "Gen1 maximum yaw rate, Fig. 15: the yaw-test gait", "yaw_gen1", "yaw",
                "one factor on the three Gen2 thrust-law anchors, Nrr from the Gen2 C_dc on the Gen1 hull"),
    Calibration("fins", ("k_lift",), GEN1, "Gen1 maximum heave rate, Fig. 14: Phi_bias = 45 deg on all fins",
                "heave_gen1", "heave", "with Zw = s^2 times Gen2's (fin area) and Zww from the Gen2 C_dc"),
    Calibration("fins", ("thrust_flow_slope",), GEN1, "Gen1 maximum forward speed, Fig. 13: kappa = 1 on all fins",
                "surge_gen1", "surge", "after the Gen1 thrust scale"),
)


def open_loop_steady_states(set_name):
    """The open-loop steady heave (m/s), yaw (rad/s) and surge (m/s) that the
    parameter files give, in closed form through the block models.

    heave: all four fins at Phi_max, hover curvature; yaw: left fins at
    kappa_balance, right fins at 0; surge: all fins at kappa = 1.
    """
    fins = QuasiSteadyFins(parameter_set=set_name)
    p = Vehicle(parameter_set=set_name).params
    hover = zero_thrust_curvature(*thrust_law_coefficients(
        *(fins.params[n] for n in ("thrust_reverse", "thrust_balance", "kappa_balance", "thrust_forward"))))
    bias = fins.params["Phi_max"]
    Z = fins.body_forces(*fins.fin_forces([bias] * 4, [hover] * 4, 0.0))[2]
    kb = fins.params["kappa_balance"]
    N = fins.body_forces(*fins.fin_forces([0.0] * 4, [kb, kb, 0.0, 0.0], 0.0))[5]
    X0 = fins.body_forces(*fins.fin_forces([0.0] * 4, [1.0] * 4, 0.0))[0]
    X1 = fins.body_forces(*fins.fin_forces([0.0] * 4, [1.0] * 4, 1.0))[0] - X0
    return {"heave": positive_root(-p["Zww"], -p["Zw"], Z),
            "yaw": positive_root(-p["Nrr"], -p["Nr"], N),
            "surge": positive_root(-p["Xuu"], -p["Xu"] - X1, X0)}


# --------------------------------------------------------------------------
# the numbers of intro.md, choices.md and calibration.md
# --------------------------------------------------------------------------
def prose_numbers():
    """Every number the intro, the modelling choices and the calibration quote, by placeholder."""
    derived = derivation.derive_all()
    gain = {name: spec.default for name, spec in CONTROLLER.items()}
    return {**_hull_numbers(derived), **_damping_numbers(derived), **_gen1_numbers(derived),
            **_surge_numbers(derived), **_gain_numbers(derived, gain), **_rate_numbers(derived, gain),
            **_realistic_sensor_numbers()}


def _hull_numbers(derived):
    """The spheroid hull, its mass properties and added mass, and the Munk moment scaled out."""
    P, A = derivation.PAPER, derivation.ASSUMED
    v2, v1 = derived[GEN2]["vehicle"], derived[GEN1]["vehicle"]
    L2, L1, D2 = P["L_gen2"], P["L_gen1"], A["D_gen2"]
    s = L1 / L2
    k2 = derivation.Hull(L=L2, D=D2, rho=A["rho"]).lamb_coefficients()[1]
    return {
        "L2": quoted(L2), "L1": quoted(L1), "D2": quoted(D2), "D1": quoted(D2 * s), "s": quoted(s),
        "s2": quoted(s * s), "inv_s": quoted(1 / s), "LD": quoted(L2 / D2), "V2": quoted(v2["volume"], 4),
        "m2": quoted(v2["m"], 4), "m1": quoted(v1["m"], 4),
        "Ix2": quoted(v2["Ix"]), "Iy2": quoted(v2["Iy"]),
        "BG2_cm": quoted(-v2["zb"] * 100), "BGW2": quoted(_restoring(v2)), "BGW1": quoted(_restoring(v1)),
        "k1": quoted(-v2["Xudot"] / v2["m"]), "Xudot2": quoted(v2["Xudot"]),
        "k2": quoted(k2), "k2_pct": quoted(100 * (1 - k2), 2),
        "Yvdot2": quoted(v2["Yvdot"], 4), "Mqdot2": quoted(v2["Mqdot"]),
        "munk_factor": quoted(VEHICLE["munk_factor"].default),
        "munk_stiffness": quoted(abs(v2["Zwdot"] - v2["Xudot"]) * P["surge_gen2"] ** 2),
    }


def _restoring(vehicle):
    """The hydrostatic roll and pitch stiffness BG W (N m/rad) of a vehicle's values."""
    return -vehicle["zb"] * vehicle["m"] * vehicle["g"]


def _damping_numbers(derived):
    """The Gen2 cross-flow drag from the yaw test and the fins' heave damping from the heave test."""
    P = derivation.PAPER
    v2, f2 = derived[GEN2]["vehicle"], derived[GEN2]["fins"]
    lift2 = 4 * abs(f2["k_lift"]) * P["Phi_heave"]
    w_hull = math.sqrt(lift2 / -v2["Zww"])
    return {
        "Cd_cross": quoted(derived[GEN2]["calibration"]["Cd_cross"]),
        "Nrr2": quoted(v2["Nrr"], 4), "Zww2": quoted(v2["Zww"], 4),
        "T_bal": quoted(f2["thrust_balance"]), "x_fin2": quoted(f2["x_F"]), "y_fin2": quoted(f2["y_R"]),
        "yaw_moment2": quoted(4 * f2["thrust_balance"] * f2["y_R"]), "yaw2_deg": quoted(math.degrees(P["yaw_gen2"])),
        "yaw2_rad": quoted(P["yaw_gen2"]),
        "klift2": quoted(abs(f2["k_lift"])), "Phi_heave": quoted(P["Phi_heave"]),
        "fin_lift2": quoted(abs(f2["k_lift"]) * P["Phi_heave"]), "lift2": quoted(lift2),
        "heave2_cm": quoted(P["heave_gen2"] * 100), "w_hull_cm": quoted(w_hull * 100),
        "w_hull_ratio": quoted(w_hull / P["heave_gen2"], 2),
        "Zww_needed": quoted(lift2 / P["heave_gen2"] ** 2),
        "Zww_factor": quoted(lift2 / P["heave_gen2"] ** 2 / -v2["Zww"], 2),
        "Zw2": quoted(v2["Zw"], 4), "lin_share": quoted(100 * -v2["Zw"] * P["heave_gen2"] / lift2, 3),
        "Kp2": quoted(v2["Kp"]), "Mq2": quoted(v2["Mq"]),
    }


def _gen1_numbers(derived):
    """Gen1 by geometric similarity, its fins calibrated to its own open-loop states."""
    P = derivation.PAPER
    v1, f1 = derived[GEN1]["vehicle"], derived[GEN1]["fins"]
    f2 = derived[GEN2]["fins"]
    thrust_scale = derived[GEN1]["calibration"]["thrust_scale"]
    s = P["L_gen1"] / P["L_gen2"]
    return {
        "heave1_cm": quoted(P["heave_gen1"] * 100), "heave_ratio": quoted(P["heave_gen1"] / P["heave_gen2"]),
        "Zw1": quoted(v1["Zw"], 4), "klift1": quoted(f1["k_lift"], 4),
        "klift_ratio": quoted(f1["k_lift"] / f2["k_lift"]),
        "thrust_scale1": quoted(thrust_scale), "thrust_scale1_pct": quoted(100 * thrust_scale, 2),
        "klift_ratio_pct": quoted(100 * f1["k_lift"] / f2["k_lift"], 2),
        "s4_yaw": quoted(s ** 4 * (P["yaw_gen1"] / P["yaw_gen2"]) ** 2),
        "slope1": quoted(f1["thrust_flow_slope"], 4),
        "U_zero1": quoted(-f1["thrust_forward"] / f1["thrust_flow_slope"]),
        "yaw1_deg": quoted(math.degrees(P["yaw_gen1"])), "surge1": quoted(P["surge_gen1"]),
    }


def _surge_numbers(derived):
    """The axial drag, the thrust-flow slope, the thrust-curvature law (6) and the gaits on it."""
    P = derivation.PAPER
    v2, f2, c2 = (derived[GEN2][b] for b in ("vehicle", "fins", "controller"))
    a, b, c = thrust_law_coefficients(f2["thrust_reverse"], f2["thrust_balance"], f2["kappa_balance"],
                                      f2["thrust_forward"])
    # the other reading of "a reduction in fin curvature (60 %)": kappa_balance = 0.6
    a6, b6, c6 = thrust_law_coefficients(f2["thrust_reverse"], f2["thrust_balance"], 0.6, f2["thrust_forward"])
    return {
        "Cd_axial": quoted(derivation.ASSUMED["Cd_axial"]), "Xuu2": quoted(v2["Xuu"], 4),
        "T_fwd": quoted(f2["thrust_forward"]), "T_fwd_total": quoted(4 * f2["thrust_forward"]),
        "surge2": quoted(P["surge_gen2"]), "slope2": quoted(f2["thrust_flow_slope"], 4),
        "T_at_surge": quoted(-v2["Xuu"] * P["surge_gen2"] ** 2 / 4),
        "U_zero2": quoted(-f2["thrust_forward"] / f2["thrust_flow_slope"]),
        "law_a": quoted(a, 4), "law_b": quoted(b, 4), "law_c": quoted(c, 4),
        "law6_b": quoted(b6, 4), "law6_c": quoted(c6, 4),
        "kappa_hover6": quoted(zero_thrust_curvature(a6, b6, c6)),
        "slope_at_1": quoted(b + 2 * c), "kappa_balance": quoted(f2["kappa_balance"]),
        "kappa_hover": quoted(c2["kappa_hover"], 4), "kappa_turn": quoted(c2["kappa_turn"], 4),
        "kappa_right_raw": quoted(c2["kappa_hover"] - c2["kappa_turn"]),
    }


def _gain_numbers(derived, gain):
    """The controller gains: the paper's K_z and K_psi read, the attitude gains against the hydrostatics."""
    P = derivation.PAPER
    v2, f2, c2 = (derived[GEN2][b] for b in ("vehicle", "fins", "controller"))
    v1, f1 = derived[GEN1]["vehicle"], derived[GEN1]["fins"]
    BGW2, BGW1 = _restoring(v2), _restoring(v1)
    pitch_fin2 = 4 * abs(f2["k_lift"]) * gain["K_theta"] * f2["x_F"]
    pitch_fin1 = 4 * abs(f1["k_lift"]) * gain["K_theta"] * f1["x_F"]
    roll_fin2 = 4 * abs(f2["k_lift"]) * gain["K_phi"] * f2["y_R"]
    # the depth step of Fig. 10 with K_z read as deg/m instead of deg/cm
    bias_deg_per_m = P["K_z"] * gain["z_com"]
    w_deg_per_m = positive_root(-v2["Zww"], -v2["Zw"], 4 * abs(f2["k_lift"]) * bias_deg_per_m)
    return {
        "K_z_paper": quoted(P["K_z"]), "K_z": quoted(gain["K_z"]), "Phi_max": quoted(gain["Phi_max"]),
        "z_step_bias": quoted(gain["K_z"] * gain["z_com"]),
        "z_sat_cm": quoted(100 * gain["Phi_max"] / gain["K_z"]),
        "dive_time": quoted(gain["z_com"] / P["heave_gen2"]),
        "bias_deg_per_m": quoted(bias_deg_per_m), "w_deg_per_m_mm": quoted(1000 * w_deg_per_m, 2),
        "dive_time_deg_per_m_min": quoted(gain["z_com"] / w_deg_per_m / 60, 2),
        "K_psi": quoted(gain["K_psi"]), "psi_step_delta": quoted(gain["K_psi"] * math.pi),
        "psi_band_deg": quoted(math.degrees(c2["kappa_turn"] / gain["K_psi"])),
        "turn_time": quoted(math.pi / P["yaw_gen2"]),
        "K_theta": quoted(gain["K_theta"]), "K_phi": quoted(gain["K_phi"]), "K_q": quoted(gain["K_q"]),
        "pitch_fin2": quoted(pitch_fin2), "pitch_pct2": quoted(100 * pitch_fin2 / BGW2, 2),
        "pitch_pct1": quoted(100 * pitch_fin1 / BGW1, 2),
        "roll_pct2": quoted(100 * roll_fin2 / BGW2, 2),
        "pitch_damp2": quoted(4 * abs(f2["k_lift"]) * gain["K_q"] * f2["x_F"]), "Mq2_abs": quoted(-v2["Mq"]),
    }


def _rate_numbers(derived, gain):
    """Sample periods, the vehicle's RK4 substep against its fastest modes, the fin-flow loop."""
    v2, f2 = derived[GEN2]["vehicle"], derived[GEN2]["fins"]
    fast2, fast1 = (_fastest_rate(Vehicle(parameter_set=name), 0.0) for name in (GEN2, GEN1))
    roll_omega2 = math.sqrt(_restoring(v2) / (v2["Ix"] - v2["Kpdot"]))
    flow_loop2 = 4 * abs(f2["thrust_flow_slope"]) / (v2["m"] - v2["Xudot"])
    h_max = VEHICLE["h_max"].default
    return {
        "Ts": quoted(gain["Ts"]), "f_ctrl": quoted(1 / gain["Ts"]),
        "T_sensor": quoted(SENSORS["T_gyro"].default), "f_sensor": quoted(1 / SENSORS["T_gyro"].default),
        "h_max_ms": quoted(1000 * h_max), "fast2": quoted(fast2), "fast1": quoted(fast1),
        "h_fast2": quoted(h_max * fast2, 2), "h_fast1": quoted(h_max * fast1, 2),
        "roll_period2": quoted(2 * math.pi / roll_omega2), "tau_fast1_ms": quoted(1000 / fast1, 2),
        "flow_loop2": quoted(flow_loop2), "flow_tau2": quoted(1 / flow_loop2, 2),
    }


def _fastest_rate(vehicle, speed):
    """|lambda| (1/s) of the vehicle's fastest mode at the straight run at ``speed``."""
    return max(abs(m.value) for m in stability.modes(stability.jacobian(vehicle, speed)))


def _realistic_sensor_numbers():
    """The data-sheet values of the realistic sensors, in the units the data sheets use."""
    real = {name: spec.default for name, spec in REALISTIC.items()}
    compass_rms = real["compass_noise_density"] * math.sqrt(1 / (2 * real["T_compass"]))
    return {
        "rs_gyro_noise": quoted(math.degrees(real["gyro_noise_density"])), "rs_f_gyro": quoted(1 / real["T_gyro"]),
        "rs_gyro_res": quoted(math.degrees(real["gyro_resolution"])),
        "rs_gyro_bias": quoted(math.degrees(real["gyro_bias"])),
        "rs_accel_noise": quoted(1000 * real["accel_noise_density"] / STANDARD_GRAVITY),
        "rs_f_accel": quoted(1 / real["T_accel"]),
        "rs_accel_res": quoted(1000 * real["accel_resolution"] / STANDARD_GRAVITY),
        "rs_compass_rms": quoted(math.degrees(compass_rms)), "rs_f_compass": quoted(1 / real["T_compass"]),
        "rs_compass_res": quoted(math.degrees(real["compass_resolution"])),
        "rs_depth_res": quoted(100 * real["depth_resolution"]), "rs_f_depth": quoted(1 / real["T_depth"]),
    }


# --------------------------------------------------------------------------
# the numbers of full_vehicle.md and stability.md: the complete hydrodynamic
# vehicle (variant 6dof_full) and the linear stability of both vehicle variants
# --------------------------------------------------------------------------
def full_vehicle_numbers(default=None, full=None):
    """Every number the 6dof_full and stability sections quote, by placeholder, for the default
    and full vehicles given (None: the parameter files'), any valid hull (a sphere too)."""
    default, full = default or Vehicle(), full or FullVehicle()
    return {**_lamb_numbers(default.params, full.params), **_viscous_numbers(default.params, full),
            **_stability_numbers(full)}


def _lamb_numbers(d, f):
    """Lamb's added mass against strip theory, and the Munk moment of the full C_A."""
    hull = derivation.Hull(L=f["L_hull"], D=f["D_hull"], rho=f["rho"])
    k1, k2, k_rot = hull.lamb_coefficients()
    munk_strip, munk_lamb = d["Xudot"] - d["Zwdot"], f["Xudot"] - f["Zwdot"]
    U = derivation.PAPER["surge_gen2"]
    return {
        "LD": quoted(f["L_hull"] / f["D_hull"]), "e": quoted(math.sqrt(1 - (hull.b / hull.a) ** 2), 4),
        "k1": quoted(k1, 4), "k2": quoted(k2, 4), "k_rot": quoted(k_rot, 4),
        "Xudot": quoted(f["Xudot"]), "Yvdot": quoted(f["Yvdot"], 4), "Yvdot_strip": quoted(d["Yvdot"], 4),
        "Mqdot": quoted(f["Mqdot"]), "Mqdot_strip": quoted(d["Mqdot"]),
        "transverse_pct": percent_more(d["Yvdot"], f["Yvdot"]),
        "inertia_pct": percent_more(d["Mqdot"], f["Mqdot"]),
        "munk_pct": percent_more(munk_strip, munk_lamb),
        "munk_strip": quoted(munk_strip, 4), "munk_lamb": quoted(munk_lamb, 4),
        "munk_stiffness": quoted(munk_lamb * U * U), "BGW": quoted(_restoring(d)), "U": quoted(U),
    }


def _viscous_numbers(d, full):
    """The hull's cross-flow drag and lift and the pectoral fins' normal force of 6dof_full."""
    f = full.params
    U = derivation.PAPER["surge_gen2"]
    c_hull = 0.5 * f["rho"] * f["D_hull"] ** 2 * f["hull_lift_slope"]
    hull_moment = -f["x_hull_lift"] * c_hull
    hull_roll_arm, weight = -f["zb"], f["m"] * f["g"]    # the hull's axis above the CG (zb < 0: up)
    aspect = 2 * f["fin_span"] / f["fin_chord"]
    k_fin = full.fin_lift
    return {
        "Cd_cross": quoted(f["Cd_cross"]), "Yvv": quoted(d["Yvv"], 4), "Nrr": quoted(d["Nrr"], 4),
        "cyd": quoted(f["hull_lift_slope"]), "c_hull": quoted(c_hull, 4), "x_cp": quoted(f["x_hull_lift"]),
        "x_cp_fraction": quoted(f["x_hull_lift"] / f["L_hull"]), "hull_moment": quoted(hull_moment),
        "cancel_pct": percent_of(hull_moment, f["Xudot"] - f["Zwdot"]),
        "span": quoted(f["fin_span"]), "chord": quoted(f["fin_chord"]), "area": quoted(full.fin_area, 3),
        "aspect": quoted(aspect), "a_L": quoted(low_aspect_ratio_lift_slope(aspect), 4), "k_fin": quoted(k_fin, 4),
        "amplitude": quoted(f["fin_stroke_amplitude"]), "P_yy": quoted(full.P_yy, 4), "P_zz": quoted(full.P_zz, 4),
        "fin_heave": quoted(4 * k_fin * full.P_zz * U), "Zw": quoted(d["Zw"], 4),
        "fin_pitch": quoted(4 * k_fin * full.P_zz * U * f["x_F"] ** 2), "Mq": quoted(d["Mq"]),
        "fin_sway": quoted(4 * k_fin * full.P_yy * U), "fin_yaw": quoted(4 * k_fin * full.P_yy * U * f["x_F"] ** 2),
        "hull_sway": quoted(c_hull * U), "x_fin": quoted(f["x_F"]),
        "hull_roll_coupling": quoted(hull_roll_arm * c_hull, 2),
        # the moment BG c U v against the restoring BG W phi: the arm cancels while it is not 0
        "hull_roll_per_sideslip": quoted(math.degrees(c_hull * U * 0.1 / weight), 2) if hull_roll_arm else "0",
    }


def _stability_numbers(full):
    """The sway-yaw divergence piece by piece, the pitch onset of the bare hull, the rest modes."""
    f = full.params
    U = derivation.PAPER["surge_gen2"]
    growth = {name: _sway_yaw_growth(vehicle, 1.0)        # 1/s at 1 m/s: the growth per metre travelled
              for name, vehicle in (("bare", Vehicle(munk_factor=1.0)),
                                    ("lamb", _changed(full, hull_lift_slope=0.0, fin_stroke_amplitude=0.0)),
                                    ("hull", _changed(full, fin_stroke_amplitude=0.0)),
                                    ("full", full))}
    pitch_bare = stability.modes(stability.jacobian(Vehicle(munk_factor=1.0), U))
    pitch_onset = _bisect(lambda s: stability.largest_real_part(
        stability.modes(stability.jacobian(Vehicle(munk_factor=1.0), s)), "heave-pitch"), 0.05, U)
    amplitude_stable = _bisect(lambda a: _sway_yaw_growth(_changed(full, fin_stroke_amplitude=a), 1.0), 45.0, 90.0)
    moving_full = stability.modes(stability.jacobian(full, U))
    full_fast = max(abs(m.value) for m in moving_full)
    rest_full = stability.modes(stability.jacobian(full, 0.0))
    heave_rest = [m.value.real for m in rest_full if m.kind == "heave-pitch" and abs(m.value.imag) < 1e-9][0]
    return {
        "growth_bare": quoted(growth["bare"]), "growth_lamb": quoted(growth["lamb"]),
        "growth_hull": quoted(growth["hull"]), "growth_full": quoted(growth["full"]),
        "doubling_full": quoted(math.log(2) / growth["full"]) if growth["full"] > 0 else "never",
        "growth_full_U": quoted(growth["full"] * U), "pitch_onset": quoted(pitch_onset, 2),
        "pitch_bare": quoted(stability.largest_real_part(pitch_bare, "heave-pitch")),
        "amplitude_stable": quoted(amplitude_stable), "fast_full": quoted(full_fast),
        "h_fast_full": quoted(f["h_max"] * full_fast, 2),
        "sway_yaw_full": ", ".join(f"{m.value.real:+.3g}" for m in moving_full if m.kind == "sway-yaw"),
        "heave_rest_full": quoted(heave_rest), "heave_rest_closed": quoted(f["Zw"] / (f["m"] - f["Zwdot"])),
    }


def _changed(full, **changes):
    """The full vehicle ``full`` with some parameters changed."""
    return FullVehicle(**dict(full.params, **changes))


def _sway_yaw_growth(vehicle, speed):
    """The largest real part of the sway-yaw roots at ``speed``, 1/s."""
    return stability.largest_real_part(stability.modes(stability.jacobian(vehicle, speed)), "sway-yaw")


def _bisect(function, low, high, steps=40):
    """The x in [low, high] where function changes sign (function(low) and function(high) differ in sign)."""
    f_low = function(low)
    for _ in range(steps):
        middle = 0.5 * (low + high)
        if (function(middle) > 0) == (f_low > 0):
            low = middle
        else:
            high = middle
    return 0.5 * (low + high)
