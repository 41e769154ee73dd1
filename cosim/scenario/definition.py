"""Scenario files: what a run is, in TOML (read by :mod:`cosim.readers`), parsed
into a :class:`Scenario`; checking it against a loaded system is the runner's job
(:mod:`cosim.runner.checks`, :mod:`cosim.runner.start_values`).

Keys (all optional except ``stop_time``)::

    description = "text"              # {controller.K_z:deg/cm} quotes the run's start value in deg/cm
    parameter_set = "gen2"            # which .ssv set of the .ssp (gen2, gen1)
    stop_time = 60.0                  # s
    step_size = 0.01                  # s, communication step
    algorithm = "gauss-seidel"        # or "jacobi"
    use = { fins = "flapping" }       # block variants (cosim.catalog), or paths to .fmu files
    [parameters]                      # start values before initialization
    "controller.K_r" = 1.0            #   component.variable = value
    [[schedule]]                      # changes during the run
    time = 30.0                       #   s
    set = "controller.z_com"          #   component.variable (input or tunable parameter)
    value = 0.0
    ramp = 0.0                        #   s; > 0 moves linearly over that time
    [record]
    interval = 1                      # record every n-th communication point
    variables = ["vehicle.depth"]     # default: every output of every component and every scheduled variable
    [[metric]]                        # numbers printed in the summary
    name = "dive completion time"
    kind = "completion_time"          # a kind of cosim.scenario.metrics.KINDS
    signal = "vehicle.depth"
    ...                               # the kind's arguments (its row of KINDS): t_command, target,
                                      #   window, fraction, t_end, either_way; start documents the
                                      #   nominal start (the value at t_command counts); target and
                                      #   start may name a variable ("controller.z_com"): its start
                                      #   value in the run is taken
    unit = "s"
    scale = 1.0                       # factor applied to the value for display (e.g. 100 for cm)
    [[waypoint]]                      # a mission for the waypoint guidance (cosim.scenario.mission):
    north = 0.0                       #   m (or "50 cm", any length)
    east = 0.0                        #   m
    depth = 1.0                       #   m
    speed = 0.3                       #   m/s, on the leg towards this waypoint
"""
import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

from .. import readers
from ..catalog import DEFAULT_VARIANTS, PARAMETER_SETS, VARIANTS
from ..errors import ScenarioError, did_you_mean
from ..master.manipulators import Change
from ..quantities import convert, display_factor, pint_expression
from . import metrics
from .mission import set_mission

BUILTIN_DIR = Path(__file__).resolve().parent / "builtins"


def builtin_names():
    """The built-in scenarios' names."""
    return readers.builtin_names(BUILTIN_DIR)


def resolve_path(name_or_path):
    """A built-in scenario name or a path to a .toml file."""
    return readers.resolve(name_or_path, BUILTIN_DIR, "scenario")


TOP_KEYS = {"description", "parameter_set", "stop_time", "step_size", "algorithm", "use", "parameters",
            "schedule", "record", "metric", "waypoint"}
SCHEDULE_KEYS = {"time", "set", "value", "ramp"}
RECORD_KEYS = {"interval", "variables"}
ALGORITHMS = ("gauss-seidel", "jacobi")
METRIC_COMMON = {"name", "kind", "signal", "unit", "scale"}
METRIC_KEYS = METRIC_COMMON.union(*(kind.arguments for kind in metrics.KINDS.values()))


@dataclass
class Scenario:
    name: str
    path: Optional[Path]
    stop_time: float
    description: str = ""
    parameter_set: str = PARAMETER_SETS[0]
    step_size: float = 0.01
    algorithm: str = ALGORITHMS[0]
    use: Dict[str, str] = field(default_factory=dict)
    parameters: Dict[str, float] = field(default_factory=dict)
    schedule: List[Change] = field(default_factory=list)
    record_interval: int = 1
    record_variables: Optional[List[str]] = None
    metrics: List[dict] = field(default_factory=list)
    sources: Dict[str, str] = field(default_factory=dict)  # "component.variable" -> where its value was set
    waypoints: List[tuple] = field(default_factory=list)    # the mission, (north, east, depth, speed) in SI


def read_metric(where, metric):
    """A ``[[metric]]`` table checked against its kind's row of :data:`metrics.KINDS`."""
    readers.refuse_unknown_keys(where, metric, METRIC_KEYS)
    name = metric.get("kind")
    if name not in metrics.KINDS:
        raise ScenarioError(f"{where}: kind {name!r} is not one of {', '.join(sorted(metrics.KINDS))}"
                            f"{did_you_mean(name, metrics.KINDS)}")
    kind = metrics.KINDS[name]
    missing = sorted(kind.required - set(metric))
    if missing:
        raise ScenarioError(f"{where}: a {name} metric needs {', '.join(missing)}")
    not_for_kind = sorted(set(metric) - METRIC_COMMON - kind.arguments)
    if not_for_kind:
        raise ScenarioError(f"{where}: {', '.join(not_for_kind)} do(es) not apply to a {name} metric "
                            f"(its arguments: {', '.join(sorted(kind.arguments))})")
    checked = {"name": readers.text(f"{where}: name", metric.get("name", name)), "kind": name}
    readers.variable_name(f"{where}: signal", metric.get("signal"))
    checked["signal"] = metric["signal"]
    for key, read in metrics.ARGUMENT_READERS.items():
        if key in metric:
            checked[key] = read(f"{where}: {key}", metric[key])
    if "scale" in metric:
        checked["scale"] = readers.number(f"{where}: scale", metric["scale"])
    if "unit" in metric:
        checked["unit"] = readers.text(f"{where}: unit", metric["unit"])
    return checked


def read_change(where, entry):
    """A ``[[schedule]]`` entry as a :class:`Change`."""
    readers.refuse_unknown_keys(where, entry, SCHEDULE_KEYS)
    for required in ("time", "set", "value"):
        if required not in entry:
            raise ScenarioError(f"{where}: {required} is required")
    component, variable = readers.variable_name(f"{where}: set", entry["set"])
    time = readers.number(f"{where}: time", entry["time"])
    ramp = readers.number(f"{where}: ramp", entry.get("ramp", 0.0))
    if time < 0 or ramp < 0:
        raise ScenarioError(f"{where}: time and ramp must be >= 0 s (time = {time:g}, ramp = {ramp:g})")
    # a value with a unit ("30 cm") stays text until the system says the variable's unit
    value = entry["value"] if isinstance(entry["value"], str) else readers.number(f"{where}: value", entry["value"])
    return Change(time, component, variable, value, ramp)


def load(name_or_path):
    """Read and check a whole scenario file; raises ScenarioError naming file and key."""
    path = resolve_path(name_or_path)
    data, _ = readers.read_toml(path)
    readers.refuse_unknown_keys(str(path), data, TOP_KEYS)
    if "stop_time" not in data:
        raise ScenarioError(f"{path}: stop_time is required")
    # a key left out takes the Scenario's own default, written once there
    scenario = Scenario(name=readers.display_name(path.stem), path=path,
                        stop_time=readers.number(f"{path}: stop_time", data["stop_time"]),
                        description=readers.text(f"{path}: description", data.get("description", "")),
                        parameter_set=readers.text(f"{path}: parameter_set",
                                                   data.get("parameter_set", Scenario.parameter_set)),
                        step_size=readers.number(f"{path}: step_size", data.get("step_size", Scenario.step_size)),
                        algorithm=readers.text(f"{path}: algorithm", data.get("algorithm", Scenario.algorithm)))
    if scenario.algorithm not in ALGORITHMS:
        raise ScenarioError(f"{path}: algorithm {scenario.algorithm!r} is not gauss-seidel or jacobi"
                            f"{did_you_mean(scenario.algorithm, ALGORITHMS)}")
    use = readers.table(f"{path}: use", data.get("use", {}))
    for block, name in use.items():
        readers.text(f"{path}: use.{block}", name)
        if not name.endswith(".fmu"):
            scenario.use[block] = name
        else:  # a user's FMU, relative to the scenario file
            scenario.use[block] = str((path.parent / name).resolve())
    for key, value in readers.table(f"{path}: [parameters]", data.get("parameters", {})).items():
        readers.variable_name(f"{path}: [parameters]", key)
        scenario.parameters[key] = readers.start_value(f"{path}: [parameters] {key}", value)
        scenario.sources[key] = f"{path} [parameters]"
    for i, entry in enumerate(readers.list_of_tables(f"{path}: schedule", data.get("schedule", []))):
        scenario.schedule.append(read_change(f"{path}: [[schedule]] #{i + 1}", entry))
    record = readers.table(f"{path}: [record]", data.get("record", {}))
    readers.refuse_unknown_keys(f"{path}: [record]", record, RECORD_KEYS)
    scenario.record_interval = record.get("interval", 1)
    if "variables" in record:
        if not isinstance(record["variables"], list):
            raise ScenarioError(f"{path}: [record] variables must be a list of 'component.variable'")
        for target in record["variables"]:
            readers.variable_name(f"{path}: [record] variables", target)
        scenario.record_variables = list(record["variables"])
    for i, metric in enumerate(readers.list_of_tables(f"{path}: metric", data.get("metric", []))):
        scenario.metrics.append(read_metric(f"{path}: [[metric]] #{i + 1}", metric))
    if "waypoint" in data:
        set_mission(scenario, readers.list_of_tables(f"{path}: waypoint", data["waypoint"]), f"{path}: [[waypoint]]")
    readers.check_times(scenario.stop_time, scenario.step_size, scenario.record_interval,
                names=("stop_time", "step_size", "[record] interval"), where=str(path))
    return scenario


def apply_overrides(scenario, assignments, flag="--set"):
    """``--set comp.var=value`` strings onto the scenario's parameters."""
    for text in assignments or ():
        key, value = readers.assignment(text, flag)
        scenario.parameters[key] = value
        scenario.sources[key] = f"{flag} {text}"
    return scenario


# {component.variable} or {component.variable:unit} in a description
PLACEHOLDER = re.compile(r"\{(\w+\.\w+)(?::([^{}]+))?\}")


def fill_in(text, lookup, where):
    """``text`` with each placeholder replaced by the variable's value in the run,
    ``lookup(key, where) -> (value, unit)``, written in the placeholder's unit if it has one."""
    def replace(match):
        key, unit = match.group(1), match.group(2)
        value, declared = lookup(key, f"{where}: {match.group(0)}")
        if unit is None or isinstance(value, (bool, str)):
            return f"{value:g} {declared}".rstrip() if isinstance(value, float) else str(value)
        factor = display_factor(declared, unit)
        shown = (value * factor if factor is not None else
                 convert(f"{value!r} {pint_expression(declared)}", unit.strip(), f"{where}: {match.group(0)}"))
        return f"{shown:.4g} {unit.strip()}"
    return PLACEHOLDER.sub(replace, text)


def for_run(scenario, lookup):
    """The scenario as run: its description's placeholders and its metrics' targets and
    starts that name a variable filled in from the run's start values (``lookup(key, where)
    -> (value, unit)``; it raises ScenarioError for a key it does not know)."""
    where = str(scenario.path) if scenario.path else scenario.name
    return dataclasses.replace(
        scenario, description=fill_in(scenario.description, lookup, f"{where}: description"),
        metrics=[metrics.for_run(m, lambda key, said: lookup(key, f"{where}: {said}")[0]) for m in scenario.metrics])


def start_value_lookup(values, unit_of):
    """A ``lookup`` for :func:`for_run` over a run's start values ``{component: {variable:
    value}}``; ``unit_of(component, variable)`` gives the variable's declared unit."""
    def lookup(key, where):
        component, variable = key.split(".")
        if variable not in values.get(component, {}):
            raise ScenarioError(f"{where}: {key} has no start value in this run (not a parameter or "
                                "input of any component)")
        return values[component][variable], unit_of(component, variable)
    return lookup


def nominal_value(scenario, key, where):
    """(value, unit) of ``key`` as the scenario starts it on its parameter set's blocks, read off
    the catalog's FMU sources (no system built): the scenario's [parameters] over the set's value."""
    component, variable = key.split(".")
    variant = scenario.use.get(component, DEFAULT_VARIANTS.get(component))
    recipe = VARIANTS.get(component, {}).get(variant)
    spec = recipe.slave_class().specs.get(variable) if recipe is not None else None
    if spec is None:
        raise ScenarioError(f"{where}: {key} is not a parameter of the {component} block's {variant} variant")
    value = scenario.parameters.get(key, spec.values.get(scenario.parameter_set, spec.default))
    if isinstance(value, str) and spec.type not in ("String", "Boolean"):
        value = convert(value, spec.unit, where)
    return value, spec.unit or ""


def nominal(scenario):
    """The scenario with its description and metric targets filled in with its own start values."""
    return for_run(scenario, lambda key, where: nominal_value(scenario, key, where))
