"""``uuv-cosim modelcard``: the model card ``docs/model.md``, generated.

The card is rendered from three sources so that it cannot drift from the code:

* the parameter files ``fmus/<block>/parameters.json`` (every parameter with
  unit, Gen2 and Gen1 value, description and source);
* the slave classes' ports (``VehicleSlave.inputs`` / ``.outputs`` etc.);
* :func:`cosim.derivation.derive_all` and the block models, for every number
  quoted in the hand-written prose (kept below as string constants with
  ``{placeholders}``).

``main([])`` writes the card; ``main(["--check"])`` returns 1 when the file on
disk differs from :func:`render`.
"""
import importlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..catalog import DEFAULT_VARIANTS, VARIANTS
from ..quantities import format_range
from . import derivation

SETS = ("gen2", "gen1")
SOURCE_KINDS = ("paper", "derived", "calibrated", "assumed", "chosen", "interface", "ideal")


# --------------------------------------------------------------------------
# the blocks, from the build recipes (one FMU per block)
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Block:
    """One FMU of the card: folder name, FMI model identifier, slave class, model module."""
    name: str
    identifier: str
    slave: type
    model: object

    @property
    def specs(self):
        return self.slave.specs


def blocks():
    """The blocks (the four of Fig. 7 and the environment) in the order of the build recipes."""
    found = []
    for block, variant in DEFAULT_VARIANTS.items():
        recipe = VARIANTS[block][variant]
        model_module = importlib.import_module(f"fmus.{recipe.block}.model")
        found.append(Block(recipe.block, recipe.identifier, recipe.slave_class(), model_module))
    return tuple(found)


# --------------------------------------------------------------------------
# formatting
# --------------------------------------------------------------------------
def format_value(value, kind="Real", digits=5):
    """A parameter value for a table: booleans as true/false, integers exact,
    reals with ``digits`` significant digits (no negative zero)."""
    if kind == "Boolean" or isinstance(value, bool):
        return "true" if value else "false"
    if kind == "String" or isinstance(value, str):
        return f"`{value}`"
    if kind == "Integer":
        return str(int(value))
    text = f"{float(value):.{digits}g}"
    return "0" if text in ("-0", "0") else text


def _g(value, digits=3):
    """A number for the prose."""
    return format_value(value, digits=digits)


def _cell(text):
    """Text safe inside a Markdown table cell."""
    return str(text).replace("\\", "\\\\").replace("|", "\\|").replace("*", "\\*").replace("\n", " ")


def _unit(unit):
    return f"`{unit}`" if unit else "-"


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _source(spec):
    first, second = (spec.sources.get(s, "") for s in SETS)
    if first == second:
        return _cell(first)
    return f"Gen2: {_cell(first)}; Gen1: {_cell(second)}"


def parameter_table(block):
    """Every parameter of ``block``: name, unit, Gen2, Gen1, range, description, source."""
    rows = []
    for name, spec in block.specs.items():
        label = f"`{name}`" + (" (tunable)" if spec.variability == "tunable" else "")
        rows.append([label, _unit(spec.unit),
                     format_value(spec.values["gen2"], spec.type), format_value(spec.values["gen1"], spec.type),
                     format_range(spec, "bounds"), _cell(spec.description), _source(spec)])
    return _table(["parameter", "unit", "Gen2", "Gen1", "range", "description", "source"], rows)


def input_table(block):
    if not block.slave.inputs:
        return "None: the block's outputs depend on its parameters and on time only."
    rows = [[f"`{p.name}`", _unit(p.unit), format_value(p.start), _cell(p.description)]
            for p in block.slave.inputs]
    return _table(["input", "unit", "start", "description"], rows)


def output_table(block):
    all_inputs = {p.name for p in block.slave.inputs}
    rows = []
    for port in block.slave.outputs:
        if not port.depends_on:
            direct = "-"
        elif set(port.depends_on) == all_inputs:
            direct = "all inputs"
        else:
            direct = ", ".join(f"`{n}`" for n in port.depends_on)
        rows.append([f"`{port.name}`", _unit(port.unit), _cell(port.description), direct])
    return _table(["output", "unit", "description", "direct feed-through from"], rows)


# --------------------------------------------------------------------------
# numbers quoted in the prose: from the derivation and the block models
# --------------------------------------------------------------------------
def _lamb_k2(L, D):
    """Lamb's transverse added-mass coefficient of a prolate spheroid (for comparison only)."""
    e = math.sqrt(1 - (D / L) ** 2)
    log_term = math.log((1 + e) / (1 - e))
    beta0 = 1 / e ** 2 - (1 - e ** 2) / (2 * e ** 3) * log_term
    return beta0 / (2 - beta0)


def _positive_root(a, b, c):
    """The positive root x of a x^2 + b x = c (a, b >= 0, c > 0)."""
    if a == 0:
        return c / b
    return (-b + math.sqrt(b * b + 4 * a * c)) / (2 * a)


def _linear_modes(set_name):
    """Eigenvalues (1/s) of the vehicle linearised at rest, no forces (central differences)."""
    from fmus.vehicle.model import Vehicle
    vehicle = Vehicle(parameter_set=set_name)
    x0, tau, current = np.zeros(12), np.zeros(6), np.zeros(3)
    jacobian = np.zeros((12, 12))
    for i in range(12):
        dx = np.zeros(12)
        dx[i] = 1e-6
        jacobian[:, i] = (vehicle.derivatives(x0 + dx, tau, current)
                          - vehicle.derivatives(x0 - dx, tau, current)) / 2e-6
    return np.linalg.eigvals(jacobian)


def open_loop_steady_states(set_name):
    """The open-loop steady heave (m/s), yaw (rad/s) and surge (m/s) that the
    parameter files give, in closed form through the block models.

    heave: all four fins at Phi_max, hover curvature; yaw: left fins at
    kappa_balance, right fins at 0; surge: all fins at kappa = 1.
    """
    from fmus.fins.model import QuasiSteadyFins, thrust_law_coefficients, zero_thrust_curvature
    from fmus.vehicle.model import Vehicle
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
    return {"heave": _positive_root(-p["Zww"], -p["Zw"], Z),
            "yaw": _positive_root(-p["Nrr"], -p["Nr"], N),
            "surge": _positive_root(-p["Xuu"], -p["Xu"] - X1, X0)}


def numbers():
    """Every number the prose quotes, formatted, by placeholder name."""
    from fmus.controller.model import SPECS as CONTROLLER
    from fmus.fins.model import thrust_law_coefficients, zero_thrust_curvature
    from fmus.sensors.model import SPECS as SENSORS
    from fmus.vehicle.model import SPECS as VEHICLE

    P, A = derivation.PAPER, derivation.ASSUMED
    derived = derivation.derive_all()
    v2, f2, c2 = (derived["gen2"][b] for b in ("vehicle", "fins", "controller"))
    v1, f1 = (derived["gen1"][b] for b in ("vehicle", "fins"))
    cal2, cal1 = derived["gen2"]["calibration"], derived["gen1"]["calibration"]
    gain = {name: CONTROLLER[name].default for name in CONTROLLER}
    L2, L1, D2 = P["L_gen2"], P["L_gen1"], A["D_gen2"]
    s = L1 / L2
    D1 = D2 * s
    x_fin2, y_fin2 = f2["x_F"], f2["y_R"]

    lift2 = 4 * abs(f2["k_lift"]) * P["Phi_heave"]
    w_hull = math.sqrt(lift2 / -v2["Zww"])
    yaw_moment2 = 4 * f2["thrust_balance"] * y_fin2
    thrust_at_surge = -v2["Xuu"] * P["surge_gen2"] ** 2 / 4
    a, b, c = thrust_law_coefficients(f2["thrust_reverse"], f2["thrust_balance"], f2["kappa_balance"],
                                      f2["thrust_forward"])
    a6, b6, c6 = thrust_law_coefficients(f2["thrust_reverse"], f2["thrust_balance"], 0.6,
                                         f2["thrust_forward"])
    BGW2 = -v2["zb"] * v2["m"] * v2["g"]
    BGW1 = -v1["zb"] * v1["m"] * v1["g"]
    pitch_fin2 = 4 * abs(f2["k_lift"]) * gain["K_theta"] * x_fin2
    pitch_fin1 = 4 * abs(f1["k_lift"]) * gain["K_theta"] * f1["x_F"]
    roll_fin2 = 4 * abs(f2["k_lift"]) * gain["K_phi"] * y_fin2
    pitch_damp2 = 4 * abs(f2["k_lift"]) * gain["K_q"] * x_fin2
    # the depth step of Fig. 10 with K_z read as deg/m instead of deg/cm
    bias_deg_per_m = P["K_z"] * gain["z_com"]
    w_deg_per_m = _positive_root(-v2["Zww"], -v2["Zw"], 4 * abs(f2["k_lift"]) * bias_deg_per_m)
    modes2, modes1 = _linear_modes("gen2"), _linear_modes("gen1")
    fast2, fast1 = max(abs(modes2)), max(abs(modes1))
    roll_omega2 = math.sqrt(BGW2 / (v2["Ix"] - v2["Kpdot"]))
    flow_loop2 = 4 * abs(f2["thrust_flow_slope"]) / (v2["m"] - v2["Xudot"])
    h_max = VEHICLE["h_max"].default
    munk_stiffness = abs(v2["Zwdot"] - v2["Xudot"]) * P["surge_gen2"] ** 2
    from fmus.sensors.model_realistic import SPECS as REALISTIC
    real = {name: spec.default for name, spec in REALISTIC.items()}
    g_n = 9.80665  # standard gravity: the data sheets' "g" (mg/LSB)
    compass_rms = real["compass_noise_density"] * math.sqrt(1 / (2 * real["T_compass"]))

    values = {
        "L2": _g(L2), "L1": _g(L1), "D2": _g(D2), "D1": _g(D1), "s": _g(s), "s2": _g(s * s),
        "inv_s": _g(1 / s), "LD": _g(L2 / D2), "V2": _g(v2["volume"], 4),
        "m2": _g(v2["m"], 4), "m1": _g(v1["m"], 4),
        "Ix2": _g(v2["Ix"]), "Iy2": _g(v2["Iy"]),
        "BG2_cm": _g(-v2["zb"] * 100), "BGW2": _g(BGW2), "BGW1": _g(BGW1),
        "k1": _g(-v2["Xudot"] / v2["m"]), "Xudot2": _g(v2["Xudot"]),
        "k2": _g(_lamb_k2(L2, D2)), "k2_pct": _g(100 * (1 - _lamb_k2(L2, D2)), 2),
        "Yvdot2": _g(v2["Yvdot"], 4), "Mqdot2": _g(v2["Mqdot"]),
        "Cd_cross": _g(cal2["Cd_cross"]), "Nrr2": _g(v2["Nrr"], 4), "Zww2": _g(v2["Zww"], 4),
        "T_bal": _g(f2["thrust_balance"]), "x_fin2": _g(x_fin2), "y_fin2": _g(y_fin2),
        "yaw_moment2": _g(yaw_moment2), "yaw2_deg": _g(math.degrees(P["yaw_gen2"])),
        "yaw2_rad": _g(P["yaw_gen2"]),
        "klift2": _g(abs(f2["k_lift"])), "Phi_heave": _g(P["Phi_heave"]),
        "fin_lift2": _g(abs(f2["k_lift"]) * P["Phi_heave"]), "lift2": _g(lift2),
        "heave2_cm": _g(P["heave_gen2"] * 100), "w_hull_cm": _g(w_hull * 100),
        "w_hull_ratio": _g(w_hull / P["heave_gen2"], 2),
        "Zww_needed": _g(lift2 / P["heave_gen2"] ** 2), "Zww_factor": _g(lift2 / P["heave_gen2"] ** 2 / -v2["Zww"], 2),
        "Zw2": _g(v2["Zw"], 4), "lin_share": _g(100 * -v2["Zw"] * P["heave_gen2"] / lift2, 3),
        "Kp2": _g(v2["Kp"]), "Mq2": _g(v2["Mq"]),
        "heave1_cm": _g(P["heave_gen1"] * 100), "heave_ratio": _g(P["heave_gen1"] / P["heave_gen2"]),
        "Zw1": _g(v1["Zw"], 4), "klift1": _g(f1["k_lift"], 4),
        "klift_ratio": _g(f1["k_lift"] / f2["k_lift"]),
        "thrust_scale1": _g(cal1["thrust_scale"]), "thrust_scale1_pct": _g(100 * cal1["thrust_scale"], 2),
        "klift_ratio_pct": _g(100 * f1["k_lift"] / f2["k_lift"], 2),
        "s4_yaw": _g(s ** 4 * (P["yaw_gen1"] / P["yaw_gen2"]) ** 2),
        "thrust_forward1": _g(f1["thrust_forward"]), "slope1": _g(f1["thrust_flow_slope"], 4),
        "U_zero1": _g(-f1["thrust_forward"] / f1["thrust_flow_slope"]),
        "yaw1_deg": _g(math.degrees(P["yaw_gen1"])), "surge1": _g(P["surge_gen1"]),
        "Cd_axial": _g(A["Cd_axial"]), "Xuu2": _g(v2["Xuu"], 4),
        "T_fwd": _g(f2["thrust_forward"]), "T_fwd_total": _g(4 * f2["thrust_forward"]),
        "surge2": _g(P["surge_gen2"]), "slope2": _g(f2["thrust_flow_slope"], 4),
        "T_at_surge": _g(thrust_at_surge), "U_zero2": _g(-f2["thrust_forward"] / f2["thrust_flow_slope"]),
        "law_a": _g(a, 4), "law_b": _g(b, 4), "law_c": _g(c, 4),
        "law6_b": _g(b6, 4), "law6_c": _g(c6, 4),
        "kappa_hover6": _g(zero_thrust_curvature(a6, b6, c6)),
        "slope_at_1": _g(b + 2 * c), "kappa_balance": _g(f2["kappa_balance"]),
        "kappa_hover": _g(c2["kappa_hover"], 4), "kappa_turn": _g(c2["kappa_turn"], 4),
        "kappa_right_raw": _g(c2["kappa_hover"] - c2["kappa_turn"]),
        "K_z_paper": _g(P["K_z"]), "K_z": _g(gain["K_z"]), "Phi_max": _g(gain["Phi_max"]),
        "z_com_cm": _g(gain["z_com"] * 100), "z_step_bias": _g(gain["K_z"] * gain["z_com"]),
        "z_sat_cm": _g(100 * gain["Phi_max"] / gain["K_z"]),
        "dive_time": _g(gain["z_com"] / P["heave_gen2"]),
        "bias_deg_per_m": _g(bias_deg_per_m), "w_deg_per_m_mm": _g(1000 * w_deg_per_m, 2),
        "dive_time_deg_per_m_min": _g(gain["z_com"] / w_deg_per_m / 60, 2),
        "K_psi": _g(gain["K_psi"]), "psi_step_delta": _g(gain["K_psi"] * math.pi),
        "psi_band_deg": _g(math.degrees(c2["kappa_turn"] / gain["K_psi"])),
        "turn_time": _g(math.pi / P["yaw_gen2"]),
        "K_theta": _g(gain["K_theta"]), "K_phi": _g(gain["K_phi"]), "K_q": _g(gain["K_q"]),
        "K_p": _g(gain["K_p"]),
        "pitch_fin2": _g(pitch_fin2), "pitch_pct2": _g(100 * pitch_fin2 / BGW2, 2),
        "pitch_pct1": _g(100 * pitch_fin1 / BGW1, 2),
        "roll_fin2": _g(roll_fin2), "roll_pct2": _g(100 * roll_fin2 / BGW2, 2),
        "pitch_damp2": _g(pitch_damp2), "Mq2_abs": _g(-v2["Mq"]),
        "Ts": _g(gain["Ts"]), "f_ctrl": _g(1 / gain["Ts"]),
        "T_sensor": _g(SENSORS["T_gyro"].default), "f_sensor": _g(1 / SENSORS["T_gyro"].default),
        "h_max_ms": _g(1000 * h_max), "fast2": _g(fast2), "fast1": _g(fast1),
        "h_fast2": _g(h_max * fast2, 2), "h_fast1": _g(h_max * fast1, 2),
        "roll_period2": _g(2 * math.pi / roll_omega2), "tau_fast1_ms": _g(1000 / fast1, 2),
        "flow_loop2": _g(flow_loop2), "flow_tau2": _g(1 / flow_loop2, 2),
        "munk_factor": _g(VEHICLE["munk_factor"].default), "munk_stiffness": _g(munk_stiffness),
        "rs_gyro_noise": _g(math.degrees(real["gyro_noise_density"])), "rs_f_gyro": _g(1 / real["T_gyro"]),
        "rs_gyro_res": _g(math.degrees(real["gyro_resolution"])), "rs_gyro_bias": _g(math.degrees(real["gyro_bias"])),
        "rs_accel_noise": _g(1000 * real["accel_noise_density"] / g_n), "rs_f_accel": _g(1 / real["T_accel"]),
        "rs_accel_res": _g(1000 * real["accel_resolution"] / g_n),
        "rs_compass_rms": _g(math.degrees(compass_rms)), "rs_f_compass": _g(1 / real["T_compass"]),
        "rs_compass_res": _g(math.degrees(real["compass_resolution"])),
        "rs_depth_res": _g(100 * real["depth_resolution"]), "rs_f_depth": _g(1 / real["T_depth"]),
    }
    return values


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
    Calibration("vehicle", ("Nrr",), "gen2", "Gen2 open-loop yaw, Fig. 9 (simulated): left fins forward gait at "
                "reduced curvature, right fins reverse gait", "yaw_gen2", "yaw",
                "the cross-flow drag coefficient C_dc; Yvv, Zww, Mqq follow from it (derived)"),
    Calibration("vehicle", ("Zw",), "gen2", "Gen2 open-loop heave, Fig. 8 (simulated): Phi_bias = 45 deg on all fins",
                "heave_gen2", "heave", "the fins' linear heave damping, after Zww; Kp, Mq follow from it (derived)"),
    Calibration("fins", ("thrust_flow_slope",), "gen2", "Gen2 maximum forward speed, Fig. 13: kappa = 1 on all fins",
                "surge_gen2", "surge", "with Xuu fixed by the assumed axial drag coefficient"),
    Calibration("fins", ("thrust_forward", "thrust_reverse", "thrust_balance"), "gen1",
                "Gen1 maximum yaw rate, Fig. 15: the yaw-test gait", "yaw_gen1", "yaw",
                "one factor on the three Gen2 thrust-law anchors, Nrr from the Gen2 C_dc on the Gen1 hull"),
    Calibration("fins", ("k_lift",), "gen1", "Gen1 maximum heave rate, Fig. 14: Phi_bias = 45 deg on all fins",
                "heave_gen1", "heave", "with Zw = s^2 times Gen2's (fin area) and Zww from the Gen2 C_dc"),
    Calibration("fins", ("thrust_flow_slope",), "gen1", "Gen1 maximum forward speed, Fig. 13: kappa = 1 on all fins",
                "surge_gen1", "surge", "after the Gen1 thrust scale"),
)

_TARGET_FORMAT = {"yaw": (math.degrees, "deg/s"), "heave": (lambda v: 100 * v, "cm/s"),
                  "surge": (lambda v: v, "m/s")}


def calibration_table():
    specs = {block.name: block.specs for block in blocks()}
    steady = {s: open_loop_steady_states(s) for s in SETS}
    rows = []
    for cal in CALIBRATIONS:
        convert, unit = _TARGET_FORMAT[cal.steady]
        values = ", ".join(f"{n} = {format_value(specs[cal.block][n].values[cal.set_name])} "
                           f"{specs[cal.block][n].unit}" for n in cal.names)
        rows.append([", ".join(f"`{n}`" for n in cal.names) + f" ({cal.block})", cal.set_name, _cell(cal.run),
                     f"{format_value(convert(derivation.PAPER[cal.target]), digits=3)} {unit}",
                     _cell(values), f"{format_value(convert(steady[cal.set_name][cal.steady]), digits=5)} {unit}",
                     _cell(cal.how)])
    return _table(["parameter", "set", "calibrated to (open-loop run)", "target", "value",
                   "steady state of the parameter files", "how"], rows)


# --------------------------------------------------------------------------
# hand-written prose: cosim/modelcard_text/*.md, templates whose {names} are
# filled from numbers() (a literal brace is written twice)
# --------------------------------------------------------------------------
PROSE_DIR = Path(__file__).resolve().parent / "modelcard_text"


def _prose(name):
    return (PROSE_DIR / f"{name}.md").read_text(encoding="utf-8")


HEADER = _prose("header")

INTRO = _prose("intro")

CHOICES = _prose("choices")

CALIBRATION = _prose("calibration")

GAPS = (
    ("mass, inertia (from CAD, not given)", "neutrally buoyant uniform spheroid", "m, volume, Ix, Iy, Iz",
     "derived"),
    ("hull diameter and shape", "prolate spheroid, D = 0.17 m on Gen2", "volume and all hull coefficients",
     "assumed"),
    ("centres of gravity and buoyancy", "body origin at the CG, CB 1 cm above it on Gen2", "xg ... zb", "assumed"),
    ("added-mass values", "strip theory (as II.B) and Lamb's k1 in surge", "Xudot ... Nrdot", "derived"),
    ("drag coefficients (Fig. 4)", "axial C_d 0.2; one cross-flow C_dc calibrated to the yaw test; linear hull "
     "terms 0 (II.B)", "Xuu, Yvv, Zww, Mqq, Nrr; Xu, Yv, Nr", "assumed / calibrated / paper"),
    ("heave damping beyond the hull's", "linear fin damping calibrated to the heave test, also in roll and pitch",
     "Zw, Kp, Mq", "calibrated / derived"),
    ("fin centres of pressure (CFD)", "x = +-0.30 m, y = +-0.15 m, z = 0 on Gen2", "x_F, x_B, y_L, y_R, z_P",
     "assumed"),
    ("fin force/moment sum (eqs. 3-4)", "F_i = [f_T, 0, -f_L] at r_i, tau = sum of F_i and r_i x F_i",
     "fins block", "paper II.C (described)"),
    ("thrust-curvature law (6)", "quadratic through the three stated points", "thrust_reverse, thrust_balance, "
     "kappa_balance, thrust_forward", "paper"),
    ("thrust-flow slope (Fig. 6)", "linear, calibrated to the maximum forward speed", "thrust_flow_slope",
     "calibrated"),
    ("heading law (8)", "differential curvature, saturated at the yaw-test gait, speed feed-forward",
     "K_psi, K_r, kappa_hover, kappa_turn, u_max", "paper / derived"),
    ("gains K_q, K_theta, K_p, K_phi, K_r", "chosen once from the hydrostatic stiffness; K_r = 0 (Fig. 11)",
     "controller gains", "chosen"),
    ("controller and sensor rates", "20 Hz controller, 100 Hz sensors", "Ts, T_gyro ... T_depth", "assumed"),
    ("sensor characteristics", "ideal sensors, sampled and held; data-sheet noise, bias, resolution and rates "
     "in the realistic variant", "sensors block, sensors variant realistic", "ideal / data sheet"),
    ("Gen1 vehicle and fins", "geometric similarity, fin forces calibrated to Gen1's open-loop states",
     "gen1 set", "derived / calibrated"),
)

NOT_MODELLED = _prose("not_modelled")

BLOCK_INTRO = {
    "vehicle": "The hull: Fossen's 6-DOF equations with rigid-body and added mass, Coriolis terms, "
               "diagonal linear and quadratic damping on the velocity relative to the current, and "
               "restoring forces; RK4 inside the FMU.",
    "fins": "The four pectoral fins, cycle-averaged (quasi-steady): thrust from curvature and free-stream "
            "speed, lift from the stroke-angle bias, summed into a body force and moment.",
    "sensors": "Gyro (ITG-3200), accelerometer (ADXL345), compass (HMC5343 in the paper) and pressure depth "
               "sensor (SSI P51), each sampled and held at its own period; roll and pitch from the "
               "accelerometer's gravity vector (exact only when the vehicle is not accelerating).",
    "controller": "The depth law (7) to the four stroke biases and the rebuilt heading law (8) to the four "
                  "curvatures, sampled every Ts and held; an open-loop mode passes the `*_cmd` inputs through, "
                  "saturated the same way.",
    "environment": "The water around the vehicle: a uniform current in earth axes, a mean plus a seeded "
                   "first-order Gauss-Markov fluctuation per axis, sampled and held; its outputs drive the "
                   "vehicle's current inputs. Still water (exact zeros) by default, so the paper's runs are "
                   "unchanged.",
}


# --------------------------------------------------------------------------
# the complete hydrodynamic vehicle (variant 6dof_full) and the linear stability
# of both vehicle variants: sections of their own, numbers from the models
# --------------------------------------------------------------------------
def _sway_yaw_growth(vehicle, speed):
    """The largest real part of the sway-yaw roots at ``speed``, 1/s."""
    from . import stability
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


def full_vehicle_numbers():
    """Every number the 6dof_full and stability sections quote, formatted."""
    from fmus.vehicle.model import Vehicle
    from fmus.vehicle.model_6dof_full import FullVehicle, low_aspect_ratio_lift_slope

    from . import stability

    default, full = Vehicle(), FullVehicle()
    d, f = default.params, full.params
    hull = derivation.Hull(L=f["L_hull"], D=f["D_hull"], rho=f["rho"])
    k1, k2, k_rot = hull.lamb_coefficients()
    e = math.sqrt(1 - (hull.b / hull.a) ** 2)
    munk_strip, munk_lamb = d["Xudot"] - d["Zwdot"], f["Xudot"] - f["Zwdot"]
    BGW = -d["zb"] * d["m"] * d["g"]
    U = derivation.PAPER["surge_gen2"]
    c_hull = 0.5 * f["rho"] * f["D_hull"] ** 2 * f["hull_lift_slope"]
    hull_moment = -f["x_hull_lift"] * c_hull
    aspect = 2 * f["fin_span"] / f["fin_chord"]
    k_fin = full.fin_lift
    growth = {}
    for name, vehicle in (("bare", Vehicle(munk_factor=1.0)),
                          ("lamb", FullVehicle(hull_lift_slope=0.0, fin_stroke_amplitude=0.0)),
                          ("hull", FullVehicle(fin_stroke_amplitude=0.0)),
                          ("full", full)):
        growth[name] = _sway_yaw_growth(vehicle, 1.0)        # 1/s at 1 m/s: the growth per metre travelled
    pitch_bare = stability.modes(stability.jacobian(Vehicle(munk_factor=1.0), U))
    pitch_onset = _bisect(lambda s: stability.largest_real_part(
        stability.modes(stability.jacobian(Vehicle(munk_factor=1.0), s)), "heave-pitch"), 0.05, U)
    amplitude_stable = _bisect(lambda a: _sway_yaw_growth(FullVehicle(fin_stroke_amplitude=a), 1.0), 45.0, 90.0)
    full_fast = max(abs(m.value) for m in stability.modes(stability.jacobian(full, U)))
    sway_yaw_full = stability.modes(stability.jacobian(full, U))
    rest_full = stability.modes(stability.jacobian(full, 0.0))
    heave_rest = [m.value.real for m in rest_full if m.kind == "heave-pitch" and abs(m.value.imag) < 1e-9][0]
    return {
        "LD": _g(f["L_hull"] / f["D_hull"]), "e": _g(e, 4), "k1": _g(k1, 4), "k2": _g(k2, 4), "k_rot": _g(k_rot, 4),
        "Xudot": _g(f["Xudot"]), "Yvdot": _g(f["Yvdot"], 4), "Yvdot_strip": _g(d["Yvdot"], 4),
        "Mqdot": _g(f["Mqdot"]), "Mqdot_strip": _g(d["Mqdot"]),
        "transverse_pct": _g(100 * (d["Yvdot"] / f["Yvdot"] - 1), 2),
        "inertia_pct": _g(100 * (d["Mqdot"] / f["Mqdot"] - 1), 2),
        "munk_pct": _g(100 * (munk_strip / munk_lamb - 1), 2),
        "munk_strip": _g(munk_strip, 4), "munk_lamb": _g(munk_lamb, 4),
        "munk_stiffness": _g(munk_lamb * U * U), "BGW": _g(BGW), "U": _g(U),
        "Cd_cross": _g(f["Cd_cross"]), "Yvv": _g(d["Yvv"], 4), "Nrr": _g(d["Nrr"], 4),
        "cyd": _g(f["hull_lift_slope"]), "c_hull": _g(c_hull, 4), "x_cp": _g(f["x_hull_lift"]),
        "x_cp_fraction": _g(f["x_hull_lift"] / f["L_hull"]), "hull_moment": _g(hull_moment),
        "cancel_pct": _g(100 * hull_moment / munk_lamb, 2),
        "span": _g(f["fin_span"]), "chord": _g(f["fin_chord"]), "area": _g(full.fin_area, 3),
        "aspect": _g(aspect), "a_L": _g(low_aspect_ratio_lift_slope(aspect), 4), "k_fin": _g(k_fin, 4),
        "amplitude": _g(f["fin_stroke_amplitude"]), "P_yy": _g(full.P_yy, 4), "P_zz": _g(full.P_zz, 4),
        "fin_heave": _g(4 * k_fin * full.P_zz * U), "Zw": _g(d["Zw"], 4),
        "fin_pitch": _g(4 * k_fin * full.P_zz * U * f["x_F"] ** 2), "Mq": _g(d["Mq"]),
        "fin_sway": _g(4 * k_fin * full.P_yy * U), "fin_yaw": _g(4 * k_fin * full.P_yy * U * f["x_F"] ** 2),
        "hull_sway": _g(c_hull * U), "x_fin": _g(f["x_F"]),
        "growth_bare": _g(growth["bare"]), "growth_lamb": _g(growth["lamb"]), "growth_hull": _g(growth["hull"]),
        "growth_full": _g(growth["full"]), "doubling_full": _g(math.log(2) / growth["full"]),
        "growth_full_U": _g(growth["full"] * U), "pitch_onset": _g(pitch_onset, 2),
        "pitch_bare": _g(stability.largest_real_part(pitch_bare, "heave-pitch")),
        "amplitude_stable": _g(amplitude_stable), "fast_full": _g(full_fast),
        "h_fast_full": _g(f["h_max"] * full_fast, 2),
        "sway_yaw_full": ", ".join(f"{m.value.real:+.3g}" for m in sway_yaw_full if m.kind == "sway-yaw"),
        "heave_rest_full": _g(heave_rest), "heave_rest_closed": _g(f["Zw"] / (f["m"] - f["Zwdot"])),
    }


FULL_VEHICLE = _prose("full_vehicle")

STABILITY = _prose("stability")


def _block_section(block):
    doc = (block.model.__doc__ or "").strip("\n")
    return "\n\n".join([
        f"### {block.name}: `{block.identifier}.fmu`",
        BLOCK_INTRO[block.name],
        f"Model `fmus/{block.name}/model.py`, slave `fmus/{block.name}/slave.py`, "
        f"parameters `fmus/{block.name}/parameters.json`, readme `fmus/{block.name}/readme.md`. "
        "Equations, from the model's docstring:",
        "```text\n" + doc + "\n```",
        f"#### Parameters ({len(block.specs)})",
        parameter_table(block),
        f"#### Inputs ({len(block.slave.inputs)})",
        input_table(block),
        f"#### Outputs ({len(block.slave.outputs)})",
        output_table(block),
    ])


def variant_blocks():
    """Every non-default variant as a Block (model: its own module fmus/<block>/<variant>.py)."""
    found = []
    for block, variants in VARIANTS.items():
        for name, recipe in variants.items():
            if name == DEFAULT_VARIANTS[block]:
                continue
            model_module = importlib.import_module(f"fmus.{block}.{recipe.model_module}")
            found.append((name, Block(block, recipe.identifier, recipe.slave_class(), model_module)))
    return found


def _variant_section(name, block, default):
    doc = (block.model.__doc__ or "").strip("\n")
    differing = {parameter: spec for parameter, spec in block.specs.items()
                 if parameter not in default.specs or spec != default.specs[parameter]}
    changed = Block(block.name, block.identifier, type("Specs", (), {"specs": differing}), block.model)
    same_ports = (tuple(block.slave.inputs) == tuple(default.slave.inputs)
                  and [p.name for p in block.slave.outputs] == [p.name for p in default.slave.outputs])
    return "\n\n".join([
        f"### {block.name} variant `{name}`: `{block.identifier}.fmu`",
        f"`uuv-cosim run ... --use {block.name}={name}`. Model `fmus/{block.name}/{Path(block.model.__file__).name}`. "
        + ("Same inputs and outputs as the default block. " if same_ports else "")
        + "Equations, from the model's docstring:",
        "```text\n" + doc + "\n```",
        f"#### Parameters that differ from the default block ({len(differing)}; the others are the block's)",
        parameter_table(changed),
    ])


def render():
    """The model card as Markdown."""
    all_blocks = blocks()
    block_table = _table(
        ["FMU", "block", "what it is", "parameters", "inputs", "outputs"],
        [[f"`{b.identifier}`", f"`fmus/{b.name}`", _cell(b.slave.description), str(len(b.specs)),
          str(len(b.slave.inputs)), str(len(b.slave.outputs))] for b in all_blocks])
    values = dict(numbers(), block_table=block_table, calibration_table=calibration_table())
    gaps = _table(["what the paper leaves out", "how it is filled", "parameters", "source"],
                  [[_cell(c) for c in row] for row in GAPS])
    parts = [
        HEADER,
        INTRO.format(**values),
        CHOICES.format(**values),
        CALIBRATION.format(**values),
        FULL_VEHICLE.format(**full_vehicle_numbers()),
        STABILITY.format(**full_vehicle_numbers()),
        "## What the paper leaves out, and how each gap is filled\n\n" + gaps + "\n\n" + NOT_MODELLED,
        "## Blocks\n\nEvery parameter of every FMU, with its value in both sets and its source, "
        "and every input and output, as the FMUs declare them.\n",
    ]
    parts += [_block_section(b) + "\n" for b in all_blocks]
    by_name = {b.name: b for b in all_blocks}
    variants = variant_blocks()
    if variants:
        parts.append("## Variants\n\nOther fidelities of a block, with the same connectors, chosen per run "
                     "(`--use block=variant`); see `cosim/variants.py`.\n")
        parts += [_variant_section(name, b, by_name[b.name]) + "\n" for name, b in variants]
    return "\n".join(part.rstrip("\n") + "\n" for part in parts)
