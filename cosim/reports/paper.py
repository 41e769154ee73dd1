"""``uuv-cosim paper``: every validation and comparison run of the Gen2 paper,
side by side with the paper's own numbers, as ``report.md`` and one PNG per figure.

The runs are the built-in scenarios, run by the ordinary master; the numbers
are the scenarios' metrics (:mod:`cosim.scenario.metrics`). Open-loop steady states
are calibration targets (:mod:`cosim.reports.derivation`), so matching them checks the
build end to end; the closed-loop numbers are predictions of the model with
the paper's gains. ``--check`` exits 1 when a number is outside its tolerance.
A sensitivity section (:mod:`cosim.reports.sensitivity`) gives each prediction's range
over the inputs the paper leaves open; it does not enter the check.
"""
import math
import os
from dataclasses import dataclass
from typing import Optional

from ..catalog import use_table
from ..errors import RunError
from ..runner.checks import late_changes
from ..runner.plots import PNG_OPTIONS
from ..runner.runner import execute, new_execution, run
from ..scenario.definition import load
from ..study.pool import map_in_processes, started_pool
from ..system.ssd import load_system
from . import sensitivity

RAD_TO_DEG = 180.0 / math.pi


@dataclass(frozen=True)
class Row:
    """One number of the report: our metric against the paper's."""
    quantity: str
    scenario: str
    metric: str
    unit: str
    paper_simulated: Optional[float]
    paper_measured: Optional[float]
    tolerance: str          # "rel:0.05" (relative to the paper's simulated value), "abs:2", "max:15"
    kind: str               # "calibrated" or "prediction"
    note: str = ""

    def passes(self, ours):
        if not math.isfinite(ours):
            return False
        rule, value = self.tolerance.split(":")
        value = float(value)
        if rule == "rel":
            return abs(ours - self.paper_simulated) <= value * abs(self.paper_simulated)
        if rule == "abs":
            return abs(ours - self.paper_simulated) <= value
        if rule == "max":
            return ours <= value
        raise ValueError(f"unknown tolerance rule {self.tolerance!r}")


ROWS = (
    Row("Gen2 open-loop heave rate, Phi_bias = 45 deg (Fig. 8)", "heave_gen2", "steady heave rate",
        "cm/s", 3.1, 3.3, "rel:0.05", "calibrated"),
    Row("Gen2 open-loop yaw rate, yaw gait (Fig. 9)", "yaw_gen2", "steady yaw rate",
        "deg/s", 37.0, 41.0, "rel:0.05", "calibrated"),
    Row("Gen2 yaw gait net surge speed (III.B: near zero)", "yaw_gen2", "mean surge speed",
        "m/s", 0.0, None, "abs:0.01", "by construction",
        "the thrust law passes through -0.7 N and +0.7 N for the yaw gait's two curvatures"),
    Row("40 cm dive, K_z = 3: time to 90 % (Fig. 10)", "dive", "dive: time to 90 % of z_com",
        "s", 14.0, 14.0, "abs:2", "prediction"),
    Row("40 cm dive: overshoot", "dive", "dive: overshoot", "%", None, None, "max:15", "prediction"),
    Row("40 cm dive: largest depth error 25-30 s", "dive", "dive: depth error 25-30 s",
        "cm", None, None, "max:2", "prediction"),
    Row("180 deg turn in hover, K_psi = 5: time to 90 % (Fig. 11)", "turn", "turn: time to 90 % of 180 deg",
        "s", 6.0, 6.0, "abs:1", "prediction"),
    Row("180 deg turn: overshoot, K_psi only (Fig. 11/12)", "turn", "turn: overshoot", "%", None, None,
        "max:100", "prediction", "the paper shows a sustained oscillation; no number given"),
    Row("180 deg turn: overshoot with yaw-rate feedback (Fig. 12)", "turn_damped", "turn: overshoot",
        "%", None, None, "max:100", "prediction", "must be below the K_psi-only overshoot (checked)"),
    Row("Gen1 max forward speed (Fig. 13)", "surge_gen1", "max forward speed", "m/s", 0.41, None,
        "rel:0.05", "calibrated"),
    Row("Gen2 max forward speed (Fig. 13)", "surge_gen2", "max forward speed", "m/s", 1.2, None,
        "rel:0.05", "calibrated"),
    Row("Gen1 heave rate (Fig. 14)", "heave_gen1", "steady heave rate", "cm/s", 3.8, None,
        "rel:0.05", "calibrated"),
    Row("Gen1 yaw rate (Fig. 15)", "yaw_gen1", "steady yaw rate", "deg/s", 41.0, None,
        "rel:0.05", "calibrated"),
)

# figure: (title, [(scenario, label)], column, scale, y label)
FIGURES = {
    "fig08_heave": ("Fig. 8: open-loop heave rate, Phi_bias = 45 deg", [("heave_gen2", "Gen2")],
                    "vehicle.w", 100.0, "heave rate (cm/s)"),
    "fig09_yaw": ("Fig. 9: open-loop yaw rate, forward/reverse curvature differential",
                  [("yaw_gen2", "Gen2")], "vehicle.r", RAD_TO_DEG, "yaw rate (deg/s)"),
    "fig10_dive": ("Fig. 10: closed-loop depth control, K_z = 3, 40 cm command", [("dive", "depth")],
                   "vehicle.depth", 100.0, "depth (cm)"),
    "fig11_heading": ("Fig. 11: closed-loop heading control, K_psi = 5, 180 deg command",
                      [("turn", "heading")], "vehicle.psi", RAD_TO_DEG, "heading (deg)"),
    "fig12_heading_gains": ("Fig. 12: heading control, K_psi = 5 with and without yaw-rate feedback",
                            [("turn", "K_psi = 5, K_r = 0"), ("turn_damped", "K_psi = 5, K_r = 1 s/rad")],
                            "vehicle.psi", RAD_TO_DEG, "heading (deg)"),
    "fig13_surge": ("Fig. 13: open-loop maximum forward speed, Gen1 and Gen2",
                    [("surge_gen1", "Gen1"), ("surge_gen2", "Gen2")], "vehicle.u", 1.0, "surge speed (m/s)"),
    "fig14_heave": ("Fig. 14: open-loop maximum heave rate, Gen1 and Gen2",
                    [("heave_gen1", "Gen1"), ("heave_gen2", "Gen2")], "vehicle.w", 100.0, "heave rate (cm/s)"),
    "fig15_yaw": ("Fig. 15: open-loop maximum yaw rate, Gen1 and Gen2",
                  [("yaw_gen1", "Gen1"), ("yaw_gen2", "Gen2")], "vehicle.r", RAD_TO_DEG, "yaw rate (deg/s)"),
}

COMMANDS = {"dive": ("controller.z_com", 100.0), "turn": ("controller.psi_com", RAD_TO_DEG),
            "turn_damped": ("controller.psi_com", RAD_TO_DEG)}

NOT_REPRODUCED = (
    "Fig. 13's steady 1.2 m/s open loop needs the Munk moment of the added-mass Coriolis matrix "
    "scaled out (vehicle.munk_factor = 0, the default, argued in docs/model.md): with the full "
    "potential-flow C_A (munk_factor = 1) the finless hull is pitch-unstable above about 0.5 m/s "
    "(0.54 m/s from the Jacobian of `uuv-cosim stability`) and surge_gen2 pitches over (the run "
    "stops at the Euler-angle singularity). The paper's low-speed model neglects body lift (II.B); "
    "a real hull's viscous effects and the fins damp what potential flow predicts: the variant "
    "vehicle=6dof_full has them, is stable in pitch at every speed and keeps every number of this "
    "table within tolerance (`uuv-cosim paper --use vehicle=6dof_full`), but it diverges in "
    "sway-yaw at 0.61 U 1/s, so its Fig. 13 run stays straight only while nothing breaks its "
    "symmetry (`uuv-cosim stability`).",
    "The paper's simulation-against-experiment errors (0.7 cm mean depth error during the dive, 15 cm "
    "after 16 s of resurfacing, 16 deg mean heading error) compare its model with measured traces that "
    "the text does not contain; with no experimental data they cannot be recomputed. The paper blames "
    "the resurfacing error on buoyancy changes and shifting mass, and the heading error on the lab's "
    "magnetic field: our model has neither (the sensors block's hard-iron parameters can add the latter).",
)


def scenario_names():
    names = []
    for row in ROWS:
        if row.scenario not in names:
            names.append(row.scenario)
    for _, runs, *_ in FIGURES.values():
        for scenario, _ in runs:
            if scenario not in names:
                names.append(scenario)
    return names


def report_pool(workers=None):
    """The report's :class:`cosim.study.pool.WorkerPool` (one worker per core by default),
    started now so that its workers start while the caller builds the system, for
    :func:`run_report` (its runs and its sensitivity cases alike); None for 1 worker."""
    return started_pool(workers or os.cpu_count() or 1, _warm_up)


_warm = {}  # in a report's worker: the system it runs ("system") and an execution per algorithm


def _warm_up(ssp):
    """A report worker's start: the built system loaded once, its FMUs instantiated once
    for each algorithm the report's scenarios use (instances reset between runs, which
    gives the rows of fresh ones: tests/test_sweep.py)."""
    _warm["system"] = load_system(ssp)
    for name in scenario_names():
        _execution(load(name))


def _execution(scenario):
    executions = _warm.setdefault("executions", {})
    if scenario.algorithm not in executions:
        execution = new_execution(_warm["system"], scenario)
        execution.instantiate()
        executions[scenario.algorithm] = execution
    return executions[scenario.algorithm]


def _run_warm(name):
    """The built-in scenario ``name`` as :func:`cosim.runner.runner.run` runs it on the built
    system, on this worker's instances."""
    scenario = load(name)
    execution = _execution(scenario)
    result, failure = execute(execution, scenario)
    result.warnings[:0] = late_changes(scenario)
    if failure is not None:
        _warm["executions"].pop(scenario.algorithm).terminate()  # a failed instance is not reused
        raise RunError(str(failure), result)
    return result


def _run_task(task):
    """One piece of the report's work, in a worker process: a run of the FMUs
    ("run", scenario, ssp; on the worker's loaded system when it has one) or a
    sensitivity case ("case", Case, None)."""
    kind, item, ssp = task
    if kind == "case":
        return sensitivity.run_case(item)
    return _run_warm(item) if "system" in _warm else run(item, ssp=ssp)


def run_all(ssp, progress=None, workers=None):
    """{scenario: RunResult} for every run the report needs, on local worker
    processes (one per core by default; 1: in this process), costliest first.

    progress  callable(done, total, label) or None
    """
    return _run_in_processes(ssp, [], progress, workers)[0]


def run_report(ssp, progress=None, workers=None, pool=None):
    """(the runs of :func:`run_all`, their :class:`cosim.reports.sensitivity.Spread`): the
    sensitivity cases run in the same worker processes as the runs (``pool``, of
    :func:`report_pool`, started before ``ssp`` was built; None: new ones)."""
    cases = sensitivity.simulated_cases()
    results, found = _run_in_processes(ssp, cases, progress, workers, pool)
    return results, sensitivity.spread(results, found)


def _run_in_processes(ssp, cases, progress, workers, pool=None):
    """({scenario: RunResult}, {case key: sensitivity values}) of the report's runs and ``cases``."""
    names = scenario_names()
    tasks = [("run", name, ssp) for name in names] + [("case", case, None) for _, case in cases]
    costs = [load(name).stop_time for name in names] + [sensitivity.CASE_COST] * len(cases)
    if pool is None and (workers or os.cpu_count() or 1) > 1:
        with report_pool(workers) as pool:
            return _run_in_processes(ssp, cases, progress, workers, pool)
    if pool is not None:
        pool.ready(ssp)
    outcomes = map_in_processes(_run_task, tasks, workers, costs,
                                progress and (lambda done, total: progress(done, total, "runs")), pool)
    return dict(zip(names, outcomes)), {key: value for (key, _), value in zip(cases, outcomes[len(names):])}


def _error_text(ours, paper):
    if paper is None or not math.isfinite(ours):
        return "-"
    if paper == 0:
        return f"{ours - paper:+.3g}"
    return f"{100 * (ours - paper) / paper:+.1f} %"


def table(results):
    """(markdown table, all numbers within tolerance?)."""
    lines = ["| quantity | paper sim. | paper meas. | ours | error vs sim. | error vs meas. | tolerance | kind | ok |",
             "|---|---|---|---|---|---|---|---|---|"]
    ok_all = True
    for row in ROWS:
        ours = results[row.scenario].metrics[row.metric]
        ok = row.passes(ours)
        ok_all &= ok
        fmt = lambda v: "-" if v is None else f"{v:g} {row.unit}"
        lines.append(f"| {row.quantity} | {fmt(row.paper_simulated)} | {fmt(row.paper_measured)} | "
                     f"{ours:.3f} {row.unit} | {_error_text(ours, row.paper_simulated)} | "
                     f"{_error_text(ours, row.paper_measured)} | {row.tolerance} | {row.kind} | "
                     f"{'yes' if ok else 'NO'} |")
    damped = results["turn_damped"].metrics["turn: overshoot"]
    plain = results["turn"].metrics["turn: overshoot"]
    damping_ok = damped < plain
    ok_all &= damping_ok
    lines.append(f"| yaw-rate feedback reduces the turn's overshoot (Fig. 12) | damped | - | "
                 f"{plain:.1f} % -> {damped:.1f} % | - | - | smaller | prediction | "
                 f"{'yes' if damping_ok else 'NO'} |")
    return "\n".join(lines), ok_all


# a figure's layout, in inches, set rather than measured (tight_layout draws every text to measure it)
FIGURE_SIZE_IN, MARGINS_IN = (6.4, 3.6), {"left": 0.8, "right": 0.15, "bottom": 0.55, "top": 0.35}


def plot_figures(results, out_dir):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = FIGURE_SIZE_IN
    box = {"left": MARGINS_IN["left"] / width, "right": 1 - MARGINS_IN["right"] / width,
           "bottom": MARGINS_IN["bottom"] / height, "top": 1 - MARGINS_IN["top"] / height}
    paths = {}
    for name, (title, runs, column, scale, label) in FIGURES.items():
        figure = Figure(figsize=FIGURE_SIZE_IN, dpi=110)
        FigureCanvasAgg(figure)
        figure.subplots_adjust(**box)
        axis = figure.add_subplot()
        for scenario, legend in runs:
            data = results[scenario].results
            axis.plot(data["time"], data[column] * scale, label=legend)
            if scenario in COMMANDS and len(runs) == 1:
                command, command_scale = COMMANDS[scenario]
                axis.plot(data["time"], data[command] * command_scale, "--", label="command")
        if column == "vehicle.depth":
            axis.invert_yaxis()
        axis.set_xlabel("time (s)")
        axis.set_ylabel(label)
        axis.set_title(title, fontsize=9)
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=8, loc="lower right" if column == "vehicle.depth" else "best")
        path = out_dir / f"{name}.png"
        figure.savefig(path, format="png", pil_kwargs=PNG_OPTIONS)
        paths[name] = path
    return paths


def report(results, out_dir, spread=None, use=None):
    """Write report.md and the figures; returns (path, all within tolerance?).

    spread  the predictions' :class:`cosim.reports.sensitivity.Spread`; None: compute it (seconds)
    use     the variants the runs were built with (None: the defaults)
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    if spread is None:
        spread = sensitivity.compute(results)
    text, ok = table(results)
    figures = plot_figures(results, out_dir)
    chosen = " ".join(f"{block}={name}" for block, name in use_table(use).items())
    title = "# uuv-cosim against the Gen2 paper" + (f" (--use {chosen})" if chosen else "")
    lines = [title, "",
             "Every number from a run of the built FMUs through the master (`uuv-cosim paper`). "
             "*Calibrated* rows are the open-loop steady states the parameters were solved for "
             "(cosim/reports/derivation.py); *prediction* rows come out of the model with the paper's gains "
             "(K_z = 3 deg/cm, K_psi = 5) and gains chosen once (docs/model.md), never tuned to them.",
             "", "Metrics (cosim/scenario/metrics.py): steady rate = least-squares slope over the scenario's window "
             "after the transient; completion time = first time the response covers 90 % of the commanded "
             "change; overshoot = largest excursion beyond the command as a fraction of the change; "
             "depth error = largest |depth - command| over the window.", "", text, "",
             ] + sensitivity.section(spread) + [
             "## Not reproduced", ""] + [f"- {item}" for item in NOT_REPRODUCED] + ["", "## Figures", ""]
    for name, path in figures.items():
        lines += [f"![{FIGURES[name][0]}]({path.name})", ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path, ok
