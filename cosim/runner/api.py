"""The Python API: build the system and run scenarios.

    >>> import cosim
    >>> result = cosim.run("dive", overrides={"controller.K_z": 200.0})
    >>> result.results["vehicle.depth"][-1]
"""
import contextlib
import hashlib
import math
import signal
import tempfile
import threading
import time
import warnings as python_warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Optional

import numpy as np

from ..catalog import DEFAULT_VARIANTS, PARAMETER_SETS, VARIANTS, parse_fmi, parse_use, use_table
from ..errors import (
    Interrupted,
    RunError,
    ScenarioError,
    ScenarioWarning,
    SystemDescriptionError,
    UnitError,
    VariantError,
    did_you_mean,
)
from ..master.algorithms import GaussSeidel, Jacobi
from ..master.execution import Execution
from ..master.manipulators import Schedule
from ..master.observers import Recorder
from ..progress import progress_reporter
from ..quantities import convert, format_range, pint_expression
from ..readers import check_times, variable_name
from ..scenario import metrics as metric_functions
from ..scenario.definition import ALGORITHMS, Scenario, load
from ..system.packaging import build
from ..system.ssd import describe_source, load_system
from ..system.ssv import bound_parameter_file, read_ssv
from .outputs import check_format, check_output_folder, now, write_outputs


@dataclass
class RunResult:
    """What a run produced and what it was: recorded results, metric values (and
    why any is NaN), files written, and the provenance the manifest records."""
    scenario: Scenario
    results: np.ndarray
    metrics: Dict[str, float] = field(default_factory=dict)
    files: Dict[str, Path] = field(default_factory=dict)
    error: Optional[str] = None
    warnings: list = field(default_factory=list)
    metric_notes: Dict[str, str] = field(default_factory=dict)
    variants: Dict[str, str] = field(default_factory=dict)       # block -> variant (or FMU file)
    overrides: Dict[str, dict] = field(default_factory=dict)     # key -> {value, unit, source}
    units: Dict[str, str] = field(default_factory=dict)          # recorded column -> unit
    fmus: Dict[str, dict] = field(default_factory=dict)          # component -> {file, sha256, fmi_version}
    started: str = ""
    wall_time_s: float = 0.0

    @property
    def chosen_variants(self):
        """{block: variant} of the blocks not on their default variant."""
        return {b: v for b, v in self.variants.items() if DEFAULT_VARIANTS.get(b) != v}

    @property
    def variants_label(self):
        return " ".join(f"{b}={v}" for b, v in self.chosen_variants.items()) or "default"

    @property
    def fmi3_components(self):
        """The components whose FMUs are FMI 3.0 (the others are FMI 2.0)."""
        return [c for c, fmu in self.fmus.items() if fmu.get("fmi_version", "").startswith("3.")]

    @property
    def fmi_label(self):
        """"FMI 2.0", "FMI 3.0", or "FMI 3.0: fins; 2.0: the others" for a mixed system."""
        fmi3 = self.fmi3_components
        if not fmi3 or len(fmi3) == len(self.fmus):
            return "FMI 3.0" if fmi3 else "FMI 2.0"
        return f"FMI 3.0: {', '.join(fmi3)}; 2.0: the others"


def check_parameter_set(parameter_set, where=""):
    """Refuse a parameter set we have no .ssv files for; ``where`` names who asked for it."""
    if parameter_set not in PARAMETER_SETS:
        raise ScenarioError(f"{where + ': ' if where else ''}parameter set {parameter_set!r} is not one of "
                            f"{', '.join(PARAMETER_SETS)}{did_you_mean(parameter_set, PARAMETER_SETS)}")


def _parameter_values(system, parameter_set, overrides, sources=None):
    """({component: {variable: value}}, {key: {value, unit, source}} of the overrides):
    the set's .ssv files plus the overrides, checked by name, type and declared
    range, a value given with a unit ("3 deg/cm") converted to the variable's
    unit; every refusal names where the value came from (the .ssv inside its
    .ssp, the scenario file, the --set flag or the API's overrides)."""
    check_parameter_set(parameter_set)
    sources = sources or {}
    values, origin, applied, units = {}, {}, {}, {}
    for name in system.components:
        path = bound_parameter_file(system, name, parameter_set)
        source = describe_source(system, path) if path else None
        units[name] = {}
        try:
            values[name] = read_ssv(path, units[name]) if path else {}
        except SystemDescriptionError as error:  # name the file inside its archive, not the temporary copy
            raise SystemDescriptionError([p.replace(str(path), source) for p in error.problems]) from None
        for variable in values[name]:
            origin[(name, variable)] = source
    problems = []
    driven = _driven_inputs(system)
    for key, value in overrides.items():
        component, variable = key.split(".")
        where = sources.get(key, "overrides")
        if component not in system.components:
            problems.append(f"{where}: no component {component!r}{did_you_mean(component, system.components)} "
                            "(components: " + ", ".join(system.components) + ")")
            continue
        md = system.components[component].model_description
        settable = {v.name: v for v in md.modelVariables if v.causality in ("parameter", "input")}
        found = settable.get(variable)
        if found is None:
            problems.append(f"{where}: component {component} has no parameter or input {variable!r}"
                            f"{_suggest(variable, settable)} (`uuv-cosim show {component}` lists them)")
            continue
        if (component, variable) in driven:
            problems.append(f"{where}: {key} is an input the connection from {driven[component, variable]} "
                            f"drives, so a value set here is overwritten at once: set {driven[component, variable]} "
                            "(or its parameters) instead")
            continue
        if isinstance(value, str) and found.type in ("Real", "Integer"):
            try:
                value = convert(value, found.unit, f"{where}: {key}")
            except UnitError as error:
                problems.append(str(error))
                continue
            if found.type == "Integer":
                if value != round(value):
                    problems.append(f"{where}: {key} = {value!r}: {component}.{variable} is an Integer")
                    continue
                value = int(round(value))
        if (found.type == "String") != isinstance(value, str) or (found.type == "Boolean") != isinstance(value, bool):
            problems.append(f"{where}: {key} = {value!r}: {component}.{variable} is a {found.type}")
            continue
        values[component][variable] = value
        units[component].pop(variable, None)  # converted above, if it had a unit
        origin[(component, variable)] = where
        applied[key] = {"value": value, "unit": found.unit or "", "source": where}
    for component, assignments in values.items():
        variables = system.components[component].variables
        specs = block_specs(system, component)
        for variable, value in list(assignments.items()):
            declared, where = variables.get(variable), origin[(component, variable)]
            if declared is None or declared.causality not in ("parameter", "input"):
                settable = {v.name: v for v in variables.values() if v.causality in ("parameter", "input")}
                problems.append(f"{where}: component {component} has no parameter or input {variable!r}"
                                f"{_suggest(variable, settable)}")
                continue
            if declared.type not in ("Real", "Integer"):
                continue
            unit = units[component].get(variable)
            if unit and unit != (declared.unit or ""):
                try:
                    value = assignments[variable] = convert(f"{value!r} {pint_expression(unit)}", declared.unit,
                                                            f"{where}: {variable} (unit {unit!r})")
                except UnitError as error:
                    problems.append(str(error))
                    continue
            spec = specs.get(variable)
            low = float(declared.min) if declared.min is not None else -math.inf
            high = float(declared.max) if declared.max is not None else math.inf
            # our block's own declaration knows exclusive bounds (m > 0), FMI's min and max do not
            if spec.problem(value) if spec is not None else not low <= value <= high:
                unit = f" {declared.unit}" if declared.unit else ""
                interval = (format_range(spec) if spec is not None
                            else f"[{declared.min or '-inf'}, {declared.max or 'inf'}]")
                problems.append(f"{where}: {component}.{variable} = {value!r}{unit} "
                                f"is outside its declared range {interval}")
    if problems:
        raise ScenarioError("; ".join(problems))
    return values, applied


def block_specs(system, component):
    """{parameter: ParameterSpec} of a component built from one of our blocks (found by
    its FMU's model identifier), {} for any other FMU."""
    identifier = system.components[component].model_description.coSimulation.modelIdentifier
    for recipe in VARIANTS.get(component, {}).values():
        if recipe.identifier == identifier:
            return recipe.slave_class().specs
    return {}


def _suggest(name, variables):
    """A did-you-mean by spelling, else by the words of the variables' descriptions
    (``mass`` -> ``m``, "vehicle mass")."""
    hint = did_you_mean(name, variables)
    if hint:
        return hint
    word = name.lower()
    described = [v for v in variables.values() if v.description and word in v.description.lower().split()]
    if described:
        return " (did you mean " + ", ".join(f"{v.name!r}, {v.description}" for v in described[:3]) + "?)"
    return ""


def _check_targets(system, scenario):
    """Refuse schedule entries that set no input or tunable parameter, or one a connection
    drives; convert a value given with a unit ("30 cm") to the variable's unit."""
    problems = []
    for number, change in enumerate(scenario.schedule, 1):
        component = system.components.get(change.component)
        variable = None
        if component is not None:
            variable = component.variables.get(change.variable)
        ok = variable is not None and (variable.causality == "input" or variable.variability == "tunable")
        if not ok:
            problems.append(f"{scenario.path}: schedule sets {change.component}.{change.variable}, "
                            "which is not an input or tunable parameter of any component")
        elif isinstance(change.value, str):
            try:
                change.value = convert(change.value, variable.unit, f"{scenario.path}: [[schedule]] #{number} value")
            except UnitError as error:
                problems.append(str(error))
    driven = _driven_inputs(system)
    for change in scenario.schedule:
        if (change.component, change.variable) in driven:
            problems.append(f"{scenario.path}: schedule sets {change.component}.{change.variable}, "
                            "which a connection already drives")
    if problems:
        raise ScenarioError("; ".join(problems))


def _driven_inputs(system):
    """{(component, input): "source.output"} of every input a connection drives."""
    return {(c.end_element, c.end_connector): f"{c.start_element}.{c.start_connector}" for c in system.connections}


def _record_list(system, scenario):
    if scenario.record_variables is not None:
        variables = [tuple(v.split(".")) for v in scenario.record_variables]
    else:  # every output of every component, then what the schedule changes
        variables = [(name, v.name) for name, component in system.components.items()
                     for v in component.model_description.modelVariables if v.causality == "output"]
        for change in scenario.schedule:
            if (change.component, change.variable) not in variables:
                variables.append((change.component, change.variable))
    for metric in scenario.metrics:
        key = tuple(metric["signal"].split("."))
        if key not in variables:
            variables.append(key)
    unknown = [f"{c}.{v}" for c, v in variables if c not in system.components or
               v not in system.components[c].variables]
    if unknown:
        raise ScenarioError(f"{scenario.path}: cannot record {', '.join(unknown)}: no such variable")
    return variables


def evaluate_metrics(scenario, results):
    """({metric name: value in the metric's display unit}, {name: why it is NaN})."""
    values, notes = {}, {}
    t = results["time"]
    for metric in scenario.metrics:
        y = results[metric["signal"]]
        kind = metric["kind"]
        function = getattr(metric_functions, kind)
        try:
            values[metric["name"]] = _metric(function, kind, metric, t, y) * metric.get("scale", 1.0)
        except ValueError as error:  # the run is too short for the metric's window, or the like
            values[metric["name"]] = float("nan")
            notes[metric["name"]] = str(error)
        note = _why_nan(metric, t) if not math.isfinite(values[metric["name"]]) else None
        if note:
            notes[metric["name"]] = note
    return values, notes


def _metric(function, kind, metric, t, y):
    if kind in ("completion_time", "overshoot"):
        args = {k: metric[k] for k in ("fraction", "t_end", "either_way") if k in metric}
        return function(t, y, t_command=metric["t_command"], target=metric["target"], **args)
    if kind == "settling_error":
        return function(t, y, metric["target"], tuple(metric["window"]))
    return function(t, y, tuple(metric["window"]))


def _why_nan(metric, t):
    """The reason a metric came out NaN, from its definition and the recorded times."""
    end = float(t[-1])
    if "window" in metric and metric["window"][0] > end:
        a, b = metric["window"]
        return f"window {a:g}-{b:g} s lies beyond the end of the run at {end:g} s"
    if "t_command" in metric and metric["t_command"] >= end:
        return f"the command at t = {metric['t_command']:g} s lies beyond the end of the run at {end:g} s"
    if metric["kind"] == "completion_time":
        fraction = metric.get("fraction", 0.9)
        return (f"never reached {100 * fraction:g} % of the change within {end - metric['t_command']:g} s "
                "of the command")
    if metric["kind"] == "overshoot":
        until = min(end, metric.get("t_end", end))
        return f"never reached 90 % of the change by t = {until:g} s, so no overshoot is defined"
    return None


@contextlib.contextmanager
def stop_on_interrupt(execution):
    """While the block runs, Ctrl-C (SIGINT) asks ``execution`` to stop at its next
    communication point instead of raising KeyboardInterrupt wherever Python happens
    to be, possibly inside an FMU's code (pythonfmu FMUs share this interpreter).
    A second Ctrl-C interrupts at once. Only in the main thread (Python's rule)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)

    def handler(signum, frame):
        execution.request_stop()
        signal.signal(signal.SIGINT, previous)

    signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _late_changes(scenario):
    return [f"{scenario.path}: [[schedule]] #{i + 1} sets {c.component}.{c.variable} at t = {c.time:g} s, "
            f"at or after the stop time {scenario.stop_time:g} s: it is never applied"
            for i, c in enumerate(scenario.schedule) if c.time >= scenario.stop_time]


def run(scenario="dive", overrides=None, stop_time=None, step_size=None, algorithm=None,
        ssp=None, use=None, out_dir=None, progress=False, write_files=True, overwrite=False,
        parameter_set=None, data_format="csv", plot_panels=None, fmi=None):
    """Run a scenario and return a :class:`RunResult`.

    scenario   built-in name ("dive", ...), path to a .toml file, or a Scenario
    overrides  {"component.variable": value} start values (None: the scenario's)
    stop_time  s; None: the scenario's
    step_size  s, communication step; None: the scenario's
    algorithm  "gauss-seidel" or "jacobi"; None: the scenario's
    ssp        path of a built .ssp or an SSD; None: build the system afresh (seconds)
    use        {block: variant or .fmu path} (or ["block=variant"]) on top of the
               scenario's ``use``; only when ssp is None
    fmi        FMI version of the FMUs built: 2 (None: the default) or 3, or
               {block: version} for a mixed system; only when ssp is None
    out_dir    where the data file, PNG, summary and manifest go; None: write
               nothing. They are named after the scenario and the non-default
               variants (dive_fins-flapping.csv); an earlier run's files are
               never replaced unless ``overwrite``: the outputs are then named
               apart (dive_2.csv, ...)
    progress   show a progress bar on a terminal for runs longer than a few seconds
    parameter_set  "gen2" or "gen1"; None: the scenario's
    data_format    "csv" (units in the header), "mat" (MATLAB, scipy.io) or "npz"
    plot_panels    signals to plot, e.g. ["vehicle.depth", "vehicle.theta"]; None:
               those that change in the run and the metrics' signals

    Every input is checked before the run (ScenarioError, SystemDescriptionError,
    VariantError, OutputError). A run that stops early (an FMU error, a
    non-finite output) still writes what it recorded and raises RunError with
    ``.results`` set; Ctrl-C stops it at the next communication point and
    raises :class:`Interrupted` (a RunError) the same way.
    """
    if not isinstance(scenario, Scenario):
        scenario = load(scenario)
    if overrides is not None and not isinstance(overrides, dict):
        raise ScenarioError(f"overrides: expected a dict {{\"component.variable\": value}}, not {overrides!r}")
    for key, value in (overrides or {}).items():
        variable_name("overrides", key)
        if not isinstance(value, (bool, str)) and not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ScenarioError(f"overrides: {key} = {value!r} is not a finite number, a Boolean or a string")
        scenario.parameters[key] = value
        scenario.sources.setdefault(key, "overrides")
    if stop_time is not None:
        scenario.stop_time = stop_time
    if step_size is not None:
        scenario.step_size = step_size
    if parameter_set is not None:
        scenario.parameter_set = parameter_set
    if algorithm is not None:
        if algorithm not in ALGORITHMS:
            raise ScenarioError(f"algorithm {algorithm!r} is not gauss-seidel or jacobi"
                                f"{did_you_mean(algorithm, ALGORITHMS)}")
        scenario.algorithm = algorithm
    check_times(scenario.stop_time, scenario.step_size, scenario.record_interval,
                where=str(scenario.path) if stop_time is None and step_size is None else "")
    scenario.stop_time, scenario.step_size = float(scenario.stop_time), float(scenario.step_size)
    if out_dir is not None and write_files:
        check_output_folder(out_dir)
        check_format(data_format)
    check_parameter_set(scenario.parameter_set, "parameter_set" if parameter_set is not None else str(scenario.path))
    if scenario.use:
        try:
            parse_use(scenario.use)
        except VariantError as error:
            raise VariantError(f"{scenario.path}: {error}") from None
    choices = dict(scenario.use)
    choices.update(use_table(use))
    if ssp is not None and choices:
        raise VariantError("variants (use, --use) cannot apply to a built system (ssp, --ssp): "
                           "choose them when building")
    if ssp is not None and fmi is not None:
        raise VariantError("an FMI version (fmi, --fmi) cannot apply to a built system (ssp, --ssp): "
                           "choose it when building")
    versions = parse_fmi(fmi)
    late = _late_changes(scenario)
    for message in late:
        python_warnings.warn(message, ScenarioWarning, stacklevel=2)
    with tempfile.TemporaryDirectory(prefix="uuv_cosim_run_") as tmp:
        tmp = Path(tmp)
        system = load_system(ssp if ssp is not None else build(tmp / "build", choices, versions),
                             extract_dir=tmp / "ssp")
        if plot_panels:
            _check_targets(system, scenario)
            recorded = [f"{c}.{v}" for c, v in _record_list(system, scenario)]
        for name in plot_panels or ():
            if name not in recorded:
                raise ScenarioError(f"plot panel {name!r}: not recorded in this run{did_you_mean(name, recorded)}")
        execution = new_execution(system, scenario)
        try:
            result, failure = execute(execution, scenario, progress=progress)
        finally:
            execution.terminate()
    result.warnings[:0] = late
    if out_dir is not None and write_files:
        result.files = write_outputs(result, Path(out_dir), overwrite, data_format, plot_panels)
    if isinstance(failure, Interrupted):
        raise Interrupted(failure.time, result)
    if failure is not None:
        raise RunError(str(failure), result)
    return result


def new_execution(system, scenario):
    """An Execution of ``system`` stepping as the scenario says (not yet instantiated)."""
    return Execution(system, Jacobi() if scenario.algorithm == "jacobi" else GaussSeidel())


def execute(execution, scenario, progress=False):
    """Run a checked scenario on ``execution``: (RunResult, the RunError that stopped
    it or None). A fresh execution is instantiated; one that ran before is reset
    (fmi2Reset) and reused, which gives the same result as fresh instances
    (tests/test_sweep.py) without extracting or loading the FMUs again."""
    system = execution.system
    started, clock = now(), time.perf_counter()
    parameters, applied = _parameter_values(system, scenario.parameter_set, scenario.parameters, scenario.sources)
    _check_targets(system, scenario)
    variables = _record_list(system, scenario)
    recorder = Recorder(variables, scenario.record_interval)
    execution.observers[:] = [recorder]
    execution.manipulators[:] = [Schedule(scenario.schedule)]
    failure = None
    try:
        with stop_on_interrupt(execution):
            if execution.slaves:
                execution.reset()
            else:
                execution.instantiate()
            execution.apply_parameters(parameters)
            execution.initialize()
            # a run of a few seconds of simulated time ends before a bar could say anything
            report = progress_reporter("step", enabled=progress and scenario.stop_time >= 3)
            try:
                execution.run(scenario.stop_time, scenario.step_size, report)
            finally:
                if report:
                    report.close()
    except RunError as stopped:
        failure = stopped
    warnings = [message for slave in execution.slaves.values() for status, message in slave.log if status == 1]
    result = RunResult(scenario, recorder.results(), error=None if failure is None else str(failure),
                       warnings=warnings, overrides=applied, units=_units(system, variables),
                       variants=variants_of(system), fmus=fmu_checksums(system), started=started)
    if len(result.results) > 1:  # after a stop too: what the recorded rows cover is valid
        result.metrics, result.metric_notes = evaluate_metrics(scenario, result.results)
    result.wall_time_s = time.perf_counter() - clock
    return result, failure


def _units(system, variables):
    declared = {(name, v.name): v.unit for name, c in system.components.items()
                for v in c.model_description.modelVariables if v.unit}
    units = {"time": "s"}
    units.update({f"{c}.{v}": declared[c, v] for c, v in variables if (c, v) in declared})
    return units


def variants_of(system):
    """{block: variant name} of a loaded system, from its FMUs' model identifiers
    (a user's FMU by its file name)."""
    chosen = {}
    for name, component in system.components.items():
        identifier = component.model_description.coSimulation.modelIdentifier
        known = [variant for variant, recipe in VARIANTS.get(name, {}).items() if recipe.identifier == identifier]
        chosen[name] = known[0] if known else Path(component.fmu_path).name
    return chosen


def fmu_checksums(system):
    """{component: {file, sha256}}, hashed once per loaded system."""
    cached = getattr(system, "_fmu_checksums", None)
    if cached is None:
        cached = {name: {"file": Path(c.fmu_path).name,
                         "sha256": hashlib.sha256(Path(c.fmu_path).read_bytes()).hexdigest(),
                         "fmi_version": c.model_description.fmiVersion}
                  for name, c in system.components.items()}
        system._fmu_checksums = cached
    return cached

