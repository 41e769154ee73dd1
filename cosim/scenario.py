"""Scenario files: what a run is, in TOML (read with the standard ``tomllib``).

Keys (all optional except ``stop_time``)::

    description = "text"
    parameter_set = "gen2"            # which .ssv set of the .ssp (gen2, gen1)
    stop_time = 60.0                  # s
    step_size = 0.01                  # s, communication step
    algorithm = "gauss-seidel"        # or "jacobi"
    use = { fins = "flapping" }       # block variants (cosim.variants), or paths to .fmu files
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
    [[metric]]                        # numbers printed in the summary (cosim.metrics)
    name = "dive completion time"
    kind = "completion_time"          # completion_time, overshoot, steady_rate, steady_value, settling_error
    signal = "vehicle.depth"
    ...                               # the metric's arguments: t_command, target, window,
                                      #   fraction, t_end, either_way (see cosim.metrics); start
                                      #   documents the nominal start (the value at t_command counts)
    unit = "s"
    scale = 1.0                       # factor applied to the value for display (e.g. 100 for cm)
"""
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

from .master import Change

BUILTIN_DIR = Path(__file__).resolve().parent / "scenarios"
TOP_KEYS = {"description", "parameter_set", "stop_time", "step_size", "algorithm", "use", "parameters",
            "schedule", "record", "metric"}
SCHEDULE_KEYS = {"time", "set", "value", "ramp"}
RECORD_KEYS = {"interval", "variables"}
METRIC_KEYS = {"name", "kind", "signal", "t_command", "start", "target", "window", "unit", "scale",
               "fraction", "t_end", "either_way"}
METRIC_KINDS = {"completion_time", "overshoot", "steady_rate", "steady_value", "settling_error"}


class ScenarioError(ValueError):
    """A scenario file is refused before the run; the message names file and key."""


@dataclass
class Scenario:
    name: str
    path: Optional[Path]
    stop_time: float
    description: str = ""
    parameter_set: str = "gen2"
    step_size: float = 0.01
    algorithm: str = "gauss-seidel"
    use: Dict[str, str] = field(default_factory=dict)
    parameters: Dict[str, float] = field(default_factory=dict)
    schedule: List[Change] = field(default_factory=list)
    record_interval: int = 1
    record_variables: Optional[List[str]] = None
    metrics: List[dict] = field(default_factory=list)


def builtin_names():
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def resolve_path(name_or_path):
    """A built-in scenario name or a path to a .toml file."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return path
    builtin = BUILTIN_DIR / f"{name_or_path}.toml"
    if builtin.is_file():
        return builtin
    raise ScenarioError(f"no scenario {name_or_path!r}: not a file, and the built-ins are "
                        + ", ".join(builtin_names()))


def _split(where, target):
    if not isinstance(target, str) or target.count(".") != 1:
        raise ScenarioError(f"{where}: {target!r} must be 'component.variable'")
    return target.split(".")


def _unknown(where, table, allowed):
    extra = sorted(set(table) - allowed)
    if extra:
        raise ScenarioError(f"{where}: unknown key(s) {', '.join(extra)}; allowed: {', '.join(sorted(allowed))}")


def _number(where, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: {value!r} is not a number")
    return float(value)


def load(name_or_path):
    """Read and check a scenario file; raises ScenarioError naming file and key."""
    path = resolve_path(name_or_path)
    try:
        with open(path, "rb") as file:
            data = tomllib.load(file)
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read: {error}") from None
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from None
    _unknown(str(path), data, TOP_KEYS)
    if "stop_time" not in data:
        raise ScenarioError(f"{path}: stop_time is required")
    scenario = Scenario(name=path.stem, path=path, stop_time=_number(f"{path}: stop_time", data["stop_time"]),
                        description=data.get("description", ""),
                        parameter_set=data.get("parameter_set", "gen2"),
                        step_size=_number(f"{path}: step_size", data.get("step_size", 0.01)),
                        algorithm=data.get("algorithm", "gauss-seidel"))
    if scenario.algorithm not in ("gauss-seidel", "jacobi"):
        raise ScenarioError(f"{path}: algorithm {scenario.algorithm!r} is not gauss-seidel or jacobi")
    if scenario.step_size <= 0 or scenario.stop_time <= 0:
        raise ScenarioError(f"{path}: stop_time and step_size must be > 0")
    use = data.get("use", {})
    if not isinstance(use, dict) or not all(isinstance(v, str) for v in use.values()):
        raise ScenarioError(f"{path}: use must be a table of block = \"variant\"")
    for block, name in use.items():
        if not name.endswith(".fmu"):
            scenario.use[block] = name
        else:  # a user's FMU, relative to the scenario file
            scenario.use[block] = str((path.parent / name).resolve())
    for key, value in data.get("parameters", {}).items():
        _split(f"{path}: [parameters]", key)
        scenario.parameters[key] = value
    for i, entry in enumerate(data.get("schedule", [])):
        where = f"{path}: [[schedule]] #{i + 1}"
        _unknown(where, entry, SCHEDULE_KEYS)
        for required in ("time", "set", "value"):
            if required not in entry:
                raise ScenarioError(f"{where}: {required} is required")
        component, variable = _split(where, entry["set"])
        scenario.schedule.append(Change(_number(f"{where}: time", entry["time"]), component, variable,
                                        _number(f"{where}: value", entry["value"]),
                                        _number(f"{where}: ramp", entry.get("ramp", 0.0))))
    record = data.get("record", {})
    _unknown(f"{path}: [record]", record, RECORD_KEYS)
    scenario.record_interval = int(record.get("interval", 1))
    if "variables" in record:
        for target in record["variables"]:
            _split(f"{path}: [record] variables", target)
        scenario.record_variables = list(record["variables"])
    for i, metric in enumerate(data.get("metric", [])):
        where = f"{path}: [[metric]] #{i + 1}"
        _unknown(where, metric, METRIC_KEYS)
        if metric.get("kind") not in METRIC_KINDS:
            raise ScenarioError(f"{where}: kind {metric.get('kind')!r} is not one of {', '.join(sorted(METRIC_KINDS))}")
        _split(where, metric.get("signal"))
        scenario.metrics.append(dict(metric))
    return scenario


def apply_overrides(scenario, assignments):
    """``--set comp.var=value`` strings onto the scenario's parameters."""
    for text in assignments or ():
        if "=" not in text:
            raise ScenarioError(f"--set {text!r}: expected component.variable=value")
        key, value = text.split("=", 1)
        _split(f"--set {text!r}", key.strip())
        try:
            parsed = float(value)
        except ValueError:  # true/false for Booleans, else text for String parameters
            word = value.strip().lower()
            parsed = (word == "true") if word in ("true", "false") else value
        scenario.parameters[key.strip()] = parsed
    return scenario
