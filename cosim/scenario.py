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
import math
import tomllib
import zipfile
from dataclasses import dataclass, field
from difflib import get_close_matches
from pathlib import Path
from typing import Dict, List, Optional

from .master import Change

BUILTIN_DIR = Path(__file__).resolve().parent / "scenarios"
TOP_KEYS = {"description", "parameter_set", "stop_time", "step_size", "algorithm", "use", "parameters",
            "schedule", "record", "metric"}
SCHEDULE_KEYS = {"time", "set", "value", "ramp"}
RECORD_KEYS = {"interval", "variables"}
ALGORITHMS = ("gauss-seidel", "jacobi")
# every metric kind: its required arguments, its optional ones (besides name, kind, signal, unit, scale)
METRIC_ARGUMENTS = {
    "completion_time": ({"t_command", "target"}, {"start", "fraction", "either_way"}),
    "overshoot": ({"t_command", "target"}, {"start", "t_end", "either_way"}),
    "steady_rate": ({"window"}, set()),
    "steady_value": ({"window"}, set()),
    "settling_error": ({"target", "window"}, set()),
}
METRIC_KINDS = set(METRIC_ARGUMENTS)
METRIC_COMMON = {"name", "kind", "signal", "unit", "scale"}
METRIC_KEYS = METRIC_COMMON.union(*(r | o for r, o in METRIC_ARGUMENTS.values()))


class ScenarioError(ValueError):
    """A scenario (file, override or time setting) is refused before the run;
    the message names the file or flag, the key and the value at fault."""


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
    sources: Dict[str, str] = field(default_factory=dict)  # "component.variable" -> where its value was set


def builtin_names():
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def did_you_mean(name, candidates):
    """' (did you mean X?)' for the closest candidate, or ''."""
    match = get_close_matches(str(name), [str(c) for c in candidates], n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def resolve_path(name_or_path):
    """A built-in scenario name or a path to a .toml file."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return path
    builtin = BUILTIN_DIR / f"{name_or_path}.toml"
    if builtin.is_file():
        return builtin
    raise ScenarioError(f"no scenario {str(name_or_path)!r}{did_you_mean(name_or_path, builtin_names())}: "
                        "not a file, and the built-ins are " + ", ".join(builtin_names()))


def check_times(stop_time, step_size, record_interval=1, names=("stop_time", "step_size", "record interval"),
                where=""):
    """Refuse a stop time or step that is not finite and > 0, a stop time that is
    not a whole number of steps, or a record interval that is not a whole number
    >= 1. ``names`` are what the caller calls them (scenario keys, CLI flags)."""
    prefix = f"{where}: " if where else ""
    for name, value in zip(names[:2], (stop_time, step_size)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ScenarioError(f"{prefix}{name}{' ' if name.startswith('--') else ' = '}{value!r}: "
                                "must be a finite number of seconds > 0")
    steps = stop_time / step_size
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise ScenarioError(f"{prefix}{names[0]}{' ' if names[0].startswith('--') else ' = '}{stop_time:g} s "
                            f"is not a whole number of communication steps of {step_size:g} s ({names[1]})")
    if isinstance(record_interval, bool) or not isinstance(record_interval, int) or record_interval < 1:
        raise ScenarioError(f"{prefix}{names[2]} = {record_interval!r}: must be a whole number >= 1")


def _split(where, target):
    if not isinstance(target, str) or target.count(".") != 1 or not all(target.split(".")):
        raise ScenarioError(f"{where}: {target!r} must be 'component.variable'")
    return target.split(".")


def _unknown(where, table, allowed):
    extra = sorted(set(table) - allowed)
    if extra:
        hints = "".join(did_you_mean(e, allowed) for e in extra[:1])
        raise ScenarioError(f"{where}: unknown key(s) {', '.join(extra)}{hints}; "
                            f"allowed: {', '.join(sorted(allowed))}")


def _table(where, value):
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: must be a table, not {type(value).__name__} {value!r}")
    return value


def _list_of_tables(where, value):
    if not isinstance(value, list) or not all(isinstance(entry, dict) for entry in value):
        raise ScenarioError(f"{where}: must be an array of tables ([[...]] entries)")
    return value


def _text(where, value):
    if not isinstance(value, str):
        raise ScenarioError(f"{where}: {value!r} is not a string")
    return value


def _number(where, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: {value!r} is not a number")
    if not math.isfinite(value):
        raise ScenarioError(f"{where}: {value!r} is not finite")
    return float(value)


def _value(where, value):
    """A start value: a finite number, a Boolean or a string."""
    if isinstance(value, (bool, str)):
        return value
    return _number(where, value)


def _window(where, value):
    if (not isinstance(value, list) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in value)
            or value[0] >= value[1]):
        raise ScenarioError(f"{where}: {value!r} must be [t_start, t_end] in s with t_start < t_end")
    return [float(v) for v in value]


def _read(path):
    try:
        with open(path, "rb") as file:
            raw = file.read()
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read: {error.strerror or error}") from None
    if zipfile.is_zipfile(path) or b"\0" in raw[:4096]:
        hint = {".ssp": f"did you mean `uuv-cosim run SCENARIO --ssp {path}`?",
                ".fmu": f"did you mean `--use BLOCK={path}`?"}.get(path.suffix.lower(),
                                                                  "a scenario is a TOML text file")
        raise ScenarioError(f"{path}: not a scenario file (a binary file); {hint}")
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as error:
        raise ScenarioError(f"{path}: not a scenario file (not UTF-8 text: {error.reason} "
                            f"at byte {error.start})") from None
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from None


def _metric(where, metric):
    _unknown(where, metric, METRIC_KEYS)
    kind = metric.get("kind")
    if kind not in METRIC_KINDS:
        raise ScenarioError(f"{where}: kind {kind!r} is not one of {', '.join(sorted(METRIC_KINDS))}"
                            f"{did_you_mean(kind, METRIC_KINDS)}")
    required, optional = METRIC_ARGUMENTS[kind]
    missing = sorted(required - set(metric))
    if missing:
        raise ScenarioError(f"{where}: a {kind} metric needs {', '.join(missing)}")
    not_for_kind = sorted(set(metric) - METRIC_COMMON - required - optional)
    if not_for_kind:
        raise ScenarioError(f"{where}: {', '.join(not_for_kind)} do(es) not apply to a {kind} metric "
                            f"(its arguments: {', '.join(sorted(required | optional))})")
    checked = {"name": _text(f"{where}: name", metric.get("name", kind)), "kind": kind}
    _split(f"{where}: signal", metric.get("signal"))
    checked["signal"] = metric["signal"]
    for key in ("t_command", "target", "start", "t_end", "fraction", "scale"):
        if key in metric:
            checked[key] = _number(f"{where}: {key}", metric[key])
    if "fraction" in checked and not 0 < checked["fraction"] <= 1:
        raise ScenarioError(f"{where}: fraction = {checked['fraction']!r} must lie in (0, 1]")
    if "either_way" in metric:
        if not isinstance(metric["either_way"], bool):
            raise ScenarioError(f"{where}: either_way = {metric['either_way']!r} must be true or false")
        checked["either_way"] = metric["either_way"]
    if "window" in metric:
        checked["window"] = _window(f"{where}: window", metric["window"])
    if "unit" in metric:
        checked["unit"] = _text(f"{where}: unit", metric["unit"])
    return checked


def load(name_or_path):
    """Read and check a whole scenario file; raises ScenarioError naming file and key."""
    path = resolve_path(name_or_path)
    data = _read(path)
    _unknown(str(path), data, TOP_KEYS)
    if "stop_time" not in data:
        raise ScenarioError(f"{path}: stop_time is required")
    scenario = Scenario(name=path.stem, path=path, stop_time=_number(f"{path}: stop_time", data["stop_time"]),
                        description=_text(f"{path}: description", data.get("description", "")),
                        parameter_set=_text(f"{path}: parameter_set", data.get("parameter_set", "gen2")),
                        step_size=_number(f"{path}: step_size", data.get("step_size", 0.01)),
                        algorithm=_text(f"{path}: algorithm", data.get("algorithm", "gauss-seidel")))
    if scenario.algorithm not in ALGORITHMS:
        raise ScenarioError(f"{path}: algorithm {scenario.algorithm!r} is not gauss-seidel or jacobi"
                            f"{did_you_mean(scenario.algorithm, ALGORITHMS)}")
    use = _table(f"{path}: use", data.get("use", {}))
    for block, name in use.items():
        _text(f"{path}: use.{block}", name)
        if not name.endswith(".fmu"):
            scenario.use[block] = name
        else:  # a user's FMU, relative to the scenario file
            scenario.use[block] = str((path.parent / name).resolve())
    for key, value in _table(f"{path}: [parameters]", data.get("parameters", {})).items():
        _split(f"{path}: [parameters]", key)
        scenario.parameters[key] = _value(f"{path}: [parameters] {key}", value)
        scenario.sources[key] = f"{path} [parameters]"
    for i, entry in enumerate(_list_of_tables(f"{path}: schedule", data.get("schedule", []))):
        where = f"{path}: [[schedule]] #{i + 1}"
        _unknown(where, entry, SCHEDULE_KEYS)
        for required in ("time", "set", "value"):
            if required not in entry:
                raise ScenarioError(f"{where}: {required} is required")
        component, variable = _split(f"{where}: set", entry["set"])
        time, ramp = _number(f"{where}: time", entry["time"]), _number(f"{where}: ramp", entry.get("ramp", 0.0))
        if time < 0 or ramp < 0:
            raise ScenarioError(f"{where}: time and ramp must be >= 0 s (time = {time:g}, ramp = {ramp:g})")
        # a value with a unit ("30 cm") stays text until the system says the variable's unit
        value = entry["value"] if isinstance(entry["value"], str) else _number(f"{where}: value", entry["value"])
        scenario.schedule.append(Change(time, component, variable, value, ramp))
    record = _table(f"{path}: [record]", data.get("record", {}))
    _unknown(f"{path}: [record]", record, RECORD_KEYS)
    scenario.record_interval = record.get("interval", 1)
    if "variables" in record:
        if not isinstance(record["variables"], list):
            raise ScenarioError(f"{path}: [record] variables must be a list of 'component.variable'")
        for target in record["variables"]:
            _split(f"{path}: [record] variables", target)
        scenario.record_variables = list(record["variables"])
    for i, metric in enumerate(_list_of_tables(f"{path}: metric", data.get("metric", []))):
        scenario.metrics.append(_metric(f"{path}: [[metric]] #{i + 1}", metric))
    check_times(scenario.stop_time, scenario.step_size, scenario.record_interval,
                names=("stop_time", "step_size", "[record] interval"), where=str(path))
    return scenario


def parse_assignment(text, flag="--set"):
    """``component.variable=value`` -> (key, value): a number, true/false, or text."""
    if not isinstance(text, str) or "=" not in text:
        raise ScenarioError(f"{flag} {text!r}: expected component.variable=value")
    key, value = text.split("=", 1)
    key = key.strip()
    _split(f"{flag} {text!r}", key)
    try:
        parsed = float(value)
    except ValueError:  # true/false for Booleans, else text for String parameters
        word = value.strip().lower()
        parsed = (word == "true") if word in ("true", "false") else value
    else:
        if not math.isfinite(parsed):
            raise ScenarioError(f"{flag} {text!r}: {value.strip()} is not a finite number")
    return key, parsed


def apply_overrides(scenario, assignments, flag="--set"):
    """``--set comp.var=value`` strings onto the scenario's parameters."""
    for text in assignments or ():
        key, value = parse_assignment(text, flag)
        scenario.parameters[key] = value
        scenario.sources[key] = f"{flag} {text}"
    return scenario
