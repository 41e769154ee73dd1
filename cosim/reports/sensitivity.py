"""How much each closed-loop prediction of the paper report depends on what we assumed.

The paper leaves the hull diameter, the fins' centres of pressure, what "done"
means for a manoeuvre and the sample rates open; ``docs/model.md`` argues one
value for each. Here each is moved over the range of values that are also
plausible, one at a time, with everything that depends on it re-derived and
re-calibrated (``cosim.reports.derivation.derive_all(assumed)``: a thinner hull gets its
own mass, added mass and cross-flow drag coefficient, still calibrated to the
paper's open-loop heave, yaw and surge), and the dive and the turns are run again.

The runs use the pure models in the master's exchange (:mod:`cosim.reports.pure_loop`,
equal to the master's runs to the last bit) and the planar vehicle for the turns
in hover (exact in the horizontal plane: its turn metrics equal the 6-DOF
vehicle's to 1e-9), in parallel processes; the dive stops at 30 s, where its
metrics end. The nominal column and the threshold column come from the report's
own runs of the FMUs.
"""
import math
from dataclasses import dataclass, field
from typing import Dict, Optional, Tuple

from ..scenario import definition as scenario_files
from ..scenario.definition import load
from ..scenario.metrics import evaluate_metrics
from ..study.pool import map_in_processes
from . import derivation, pure_loop

L_GEN2 = derivation.PAPER["L_gen2"]


@dataclass(frozen=True)
class Case:
    """One changed assumption: derivation inputs, run parameters or the completion fraction."""
    label: str
    assumed: Dict[str, float] = field(default_factory=dict)
    parameters: Dict[str, float] = field(default_factory=dict)
    fraction: Optional[float] = None


@dataclass(frozen=True)
class Assumption:
    """An assumed input, its value in the parameter files and the plausible alternatives."""
    name: str
    nominal: str
    cases: Tuple[Case, ...]
    why: str


ASSUMPTIONS = (
    Assumption("hull diameter D", "0.17 m",
               (Case("0.12 m", assumed={"D_gen2": 0.12}), Case("0.22 m", assumed={"D_gen2": 0.22})),
               "a battery cylinder of a 1 m vehicle, L/D from 8.4 to 4.6 (the paper gives only the length)"),
    Assumption("fin lateral position y_fin", "0.15 m",
               (Case("0.12 m", assumed={"y_fin_fraction": 0.12 / L_GEN2}),
                Case("0.20 m", assumed={"y_fin_fraction": 0.20 / L_GEN2})),
               "the centre of pressure from just outside the hull radius to half a fin span further out "
               "(the paper's CFD values are not in the text)"),
    Assumption("completion threshold", "90 %", (Case("85 %", fraction=0.85), Case("95 %", fraction=0.95)),
               "what \"done in 14 s\" / \"in 6 s\" may mean when read off the paper's figures"),
    Assumption("controller period Ts", "50 ms",
               (Case("25 ms", parameters={"controller.Ts": 0.025}),
                Case("100 ms", parameters={"controller.Ts": 0.1})),
               "40 Hz to 10 Hz on the ATmega2560 (the paper gives no rate)"),
    Assumption("sensor periods", "10 ms",
               (Case("data sheet", parameters={"sensors.T_compass": 0.2, "sensors.T_depth": 0.05}),),
               "the realistic sensors' rates: HMC6343 compass at its default 5 Hz, the depth read once per "
               "20 Hz control cycle (gyro and accelerometer stay at 100 Hz)"),
)

NOT_RUN = (
    ("fin longitudinal position x_fin", "0.30 m", "0.25 / 0.35 m",
     "no effect on these runs: x_fin enters only the pitch terms (the fins' pitch moments and Mq), and the "
     "dive is a pure heave while the turn pitches by less than 1e-4 rad (checked by tests/test_paper_runs.py)"),
)


@dataclass(frozen=True)
class Prediction:
    """A closed-loop number of the report: (scenario, metric) and the paper's value, if any."""
    label: str
    scenario: str
    metric: str
    unit: str
    paper: Optional[float]
    paper_digits: float = 0.5     # half a unit of the paper's last digit: "14 s" means 13.5 to 14.5 s


PREDICTIONS = (
    Prediction("40 cm dive: time to 90 % (Fig. 10)", "dive", "dive: time to 90 % of z_com", "s", 14.0),
    Prediction("40 cm dive: overshoot", "dive", "dive: overshoot", "%", None),
    Prediction("180 deg turn: time to 90 % (Fig. 11)", "turn", "turn: time to 90 % of 180 deg", "s", 6.0),
    Prediction("180 deg turn: overshoot, K_psi only (Fig. 11/12)", "turn", "turn: overshoot", "%", None),
    Prediction("180 deg turn: overshoot, K_r = 1 s/rad (Fig. 12)", "turn_damped", "turn: overshoot", "%", None),
)

# scenario: (stop time, vehicle variant) of the sensitivity runs
RUNS = {"dive": (30.0, "6dof"), "turn": (20.0, "planar"), "turn_damped": (20.0, "planar")}


def case_parameters(case):
    """{component.variable: value}: the re-derived Gen2 set for the case's assumptions, plus its parameters."""
    derived = derivation.derive_all(case.assumed)[derivation.GEN2]
    values = {f"{block}.{name}": value for block in ("vehicle", "fins", "controller")
              for name, value in derived[block].items()}
    values.update(case.parameters)
    return values


def run_case(case, scenarios=tuple(RUNS)):
    """{(scenario, metric): value} of every metric of the scenarios (default: all the runs) for one
    case, from the pure models."""
    parameters = case_parameters(case)
    found = {}
    for name in scenarios:
        stop_time, vehicle = RUNS[name]
        scenario = scenario_files.nominal(load(name))  # metric targets as the parameter set has them
        scenario.stop_time = stop_time
        signals = sorted({m["signal"] for m in scenario.metrics})
        results = pure_loop.run(dict(parameters, **scenario.parameters), stop_time, scenario.step_size,
                                scenario.schedule, signals, vehicle=vehicle)
        for metric, value in evaluate_metrics(scenario, results)[0].items():
            found[name, metric] = value
    return found


def with_fraction(results, fraction):
    """{(scenario, metric): value} recomputed from recorded runs with another completion fraction."""
    found = {}
    for name in RUNS:
        scenario = scenario_files.nominal(load(name))
        for metric in scenario.metrics:
            if metric["kind"] == "completion_time":
                metric["fraction"] = fraction
        for metric, value in evaluate_metrics(scenario, results[name].results)[0].items():
            found[name, metric] = value
    return found


@dataclass
class Spread:
    """The predictions under every case: nominal values and {case label: values} per assumption."""
    nominal: Dict[tuple, float]
    by_case: Dict[Tuple[str, str], Dict[tuple, float]]

    def values(self, prediction):
        """Every value of one prediction over the cases (nominal included)."""
        key = (prediction.scenario, prediction.metric)
        return [self.nominal[key]] + [found[key] for found in self.by_case.values()]


def simulated_cases():
    """[((assumption, case label), Case)] of the cases with runs of their own (the
    threshold cases re-read the report's runs)."""
    return [((a.name, c.label), c) for a in ASSUMPTIONS for c in a.cases if c.fraction is None]


# a case's cost relative to a run of the FMUs of the same simulated time (measured on
# 2026-12-14: the pure loop takes about half the time per simulated second), for ordering work
CASE_COST = 0.5 * sum(stop_time for stop_time, _ in RUNS.values())


def spread(results, found):
    """The :class:`Spread` of the predictions from the report's runs ({scenario: RunResult})
    and ``found``: {case key: :func:`run_case` of it} for every :func:`simulated_cases` case."""
    nominal = {(p.scenario, p.metric): results[p.scenario].metrics[p.metric] for p in PREDICTIONS}
    by_case = {(a.name, c.label): found[a.name, c.label] if c.fraction is None else with_fraction(results, c.fraction)
               for a in ASSUMPTIONS for c in a.cases}
    return Spread(nominal, by_case)


def compute(results, workers=None, progress=None):
    """The :class:`Spread` of the predictions; ``results`` are the report's runs ({scenario: RunResult}).

    workers   processes for the runs; None: one per CPU (at most one per case)
    progress  callable(done, total, label) or None
    """
    cases = simulated_cases()
    outcomes = map_in_processes(run_case, [case for _, case in cases], workers,
                                progress=progress and (lambda done, total: progress(done, total, "sensitivity")))
    return spread(results, {key: found for (key, _), found in zip(cases, outcomes)})


def _number(value):
    return "-" if not math.isfinite(value) else f"{value:.2f}"


def table(spread):
    """Markdown: one row per prediction, the paper's number and ours, then one column per assumption."""
    header = ["prediction", "paper", "ours"] + [f"{a.name} {' / '.join(c.label for c in a.cases)} "
                                                 f"(ours: {a.nominal})" for a in ASSUMPTIONS]
    header += ["range over all", "paper's number inside"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for p in PREDICTIONS:
        key = (p.scenario, p.metric)
        cells = [p.label, "-" if p.paper is None else f"{p.paper:g} {p.unit}",
                 f"{_number(spread.nominal[key])} {p.unit}"]
        for a in ASSUMPTIONS:
            cells.append(" / ".join(_number(spread.by_case[a.name, c.label][key]) for c in a.cases))
        finite = [v for v in spread.values(p) if math.isfinite(v)]
        low, high = min(finite), max(finite)
        cells.append(f"{low:.2f} - {high:.2f} {p.unit}")
        if p.paper is None:
            cells.append("-")
        else:
            inside = low <= p.paper + p.paper_digits and high >= p.paper - p.paper_digits
            cells.append(f"{'yes' if inside else 'no'} ({p.paper - p.paper_digits:g} - "
                         f"{p.paper + p.paper_digits:g} {p.unit})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def saturated_bounds():
    """(dive, turn) times (s) to 90 % at the open-loop saturated heave and yaw rates (the
    shortest the loop can do, whatever the mass and inertia), and the depth error (m) below
    which the dive's stroke bias leaves saturation."""
    dive = scenario_files.nominal(load("dive")).metrics[0]  # its target follows the set's z_com
    turn = load("turn").metrics[0]
    P = derivation.PAPER
    controller = derivation.derive_all()[derivation.GEN2]["controller"]
    return (0.9 * dive["target"] / P["heave_gen2"], 0.9 * turn["target"] / P["yaw_gen2"],
            controller["Phi_max"] / controller["K_z"])


def section(spread):
    """The report's sensitivity section (Markdown lines)."""
    dive_bound, turn_bound, unsaturated = saturated_bounds()
    lines = ["## Sensitivity of the predictions to the assumed inputs", "",
             "Each assumption of the model that the paper leaves open, moved over its plausible range one "
             "at a time (everything that depends on it re-derived and re-calibrated to the paper's "
             "open-loop heave, yaw and surge), and the closed-loop runs repeated. The tolerances of the "
             "table above stay the paper's; this says how far our number could move under choices the "
             "paper does not fix. How the runs are made: the pure block models in the master's exchange "
             "(`cosim/reports/pure_loop.py`, equal to the FMU runs to the last bit), the planar vehicle for the "
             "turns in hover (exact in the horizontal plane), the dive to 30 s; the threshold column "
             "recomputes the metrics of the runs above.", "", table(spread), "",
             "The plausible ranges:", ""]
    for a in ASSUMPTIONS:
        lines.append(f"- {a.name} ({', '.join(c.label for c in a.cases)}; ours {a.nominal}): {a.why}.")
    for name, nominal, values, why in NOT_RUN:
        lines.append(f"- {name} ({values}; ours {nominal}): {why}.")
    lines += ["", f"What the predictions can tell: at the calibrated, saturated open-loop rates the dive "
              f"covers 90 % of its 40 cm in {dive_bound:.1f} s and the turn 90 % of 180 deg in "
              f"{turn_bound:.2f} s, for any mass and inertia. The dive's bias saturates until the last "
              f"{100 * unsaturated:.0f} cm, so its time barely depends on the hull (it is nearly the saturated "
              f"bound plus the unsaturated tail) and cannot test the mass model; the turn's time and both overshoots "
              f"depend on the yaw inertia and added inertia through the hull diameter and on the fins' "
              f"lateral arm, so they do.", ""]
    return lines
