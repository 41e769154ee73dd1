"""The sweep spec: what a sweep runs, read from TOML and checked key by key.

A sweep spec (TOML) names a scenario and the runs::

    scenario = "dive"                  # built-in name or a scenario file (relative to the spec)
    stop_time = 30.0                   # optional, s
    step_size = 0.01                   # optional, s
    parameters = { "vehicle.xg" = 0.002 }   # optional: start values of every run, over the scenario's
    seeds = [1, 2, 3]                  # optional: every component's `seed` parameter, one more axis
    use = [{}, { fins = "flapping" }]  # optional: block variants, one more axis ({} = the scenario's)
    metrics = ["dive: time to 90 % of z_com"]   # optional: which of the scenario's metrics (default all)
    traces = ["vehicle.depth"]         # optional: signals to keep per run (DIR/traces/run_<id>.csv)
    [grid]                             # the Cartesian product of these values
    "controller.K_z" = [100.0, 300.0]
    [random]                           # n draws, reproducible from seed
    n = 200
    seed = 1
    sampling = "lhs"                   # "lhs" (Latin hypercube, as scipy.stats.qmc's) or "random"
    "vehicle.m" = { uniform = [0.9, 1.1], relative = true }   # relative: a factor on the run's value
    "sensors.gyro_bias" = { normal = [0.0, 0.01] }
    "controller.K_r" = { choice = [0.0, 1.0] }
    "sensors.seed" = { integers = [0, 999999] }
    "vehicle.m,vehicle.volume" = { uniform = [0.9, 1.1], relative = true }   # one factor for both

A value may carry a unit (``"3 deg/cm"``, in [grid], parameters and choice
lists); it is converted to the variable's declared unit (the FMU's) before
anything runs (:mod:`cosim.study.validation`), so rows, sweep.csv and plots
hold numbers in that unit (manifest.json's ``units`` names it). Uniform,
integers and normal bounds are numbers in the declared unit (or factors,
relative = true).

This module checks what can be checked from the spec and its scenario alone
(keys, types, distributions, metric names, times); the names and values
against the built systems are :mod:`cosim.study.validation`'s.
"""
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

from .. import readers
from ..catalog import parse_use
from ..errors import SweepError, VariantError, did_you_mean
from ..readers import check_times
from ..scenario.definition import load as load_scenario

SPEC_KEYS = {"scenario", "stop_time", "step_size", "parameters", "seeds", "use", "metrics", "traces", "grid",
             "random"}
RANDOM_KEYS = {"n", "seed", "sampling"}
DISTRIBUTIONS = ("uniform", "normal", "integers", "choice")
SAMPLINGS = ("lhs", "random")
BUILTIN_DIR = Path(__file__).resolve().parent / "builtins"


@dataclass
class Draw:
    """One random variable of a Monte Carlo: a distribution and its arguments,
    applied to every one of its targets (``"vehicle.m,vehicle.volume"`` draws one
    factor for both: an uncertain mass that stays neutrally buoyant)."""
    kind: str
    arguments: list
    relative: bool = False
    targets: tuple = ()

    def transform(self, u):
        """The value for a uniform number u in [0, 1)."""
        if self.kind == "uniform":
            low, high = self.arguments
            return low + u * (high - low)
        if self.kind == "normal":
            from scipy.special import ndtri  # what scipy.stats.norm.ppf computes, without scipy.stats' import
            mean, sd = self.arguments
            return float(mean + sd * ndtri(min(max(u, 1e-12), 1 - 1e-12)))
        if self.kind == "integers":
            low, high = self.arguments
            return int(min(low + math.floor(u * (high - low + 1)), high))
        return self.arguments[min(int(u * len(self.arguments)), len(self.arguments) - 1)]


@dataclass
class SweepSpec:
    """A checked sweep spec (see the module docstring)."""
    path: Optional[Path]
    scenario: str
    stop_time: Optional[float] = None
    step_size: Optional[float] = None
    parameters: Dict[str, object] = field(default_factory=dict)
    seeds: List[int] = field(default_factory=list)
    use: List[Dict[str, str]] = field(default_factory=lambda: [{}])
    metrics: Optional[List[str]] = None
    traces: List[str] = field(default_factory=list)
    grid: Dict[str, list] = field(default_factory=dict)
    random: Dict[str, Draw] = field(default_factory=dict)
    n_random: int = 0
    random_seed: int = 0
    sampling: str = "random"
    text: str = ""
    units: Dict[str, str] = field(default_factory=dict)   # swept variable -> declared unit (after check_values)

    @property
    def where(self):
        """What messages call this spec (its file)."""
        return _where(self.path)

    @property
    def digest(self):
        """SHA-256 of the spec's text: what --resume matches a sweep.csv against."""
        return hashlib.sha256(self.text.encode()).hexdigest()

    @property
    def variables(self):
        """Every swept ``component.variable``, grid first, in spec order."""
        return list(self.grid) + [t for draw in self.random.values() for t in draw.targets]


def builtin_specs():
    """The built-in sweep specs' names."""
    return readers.builtin_names(BUILTIN_DIR)


def resolve_spec(name_or_path):
    """A built-in sweep name (``dive_gains``) or a path to a spec file."""
    return readers.resolve(name_or_path, BUILTIN_DIR, "sweep spec", SweepError)


def load_spec(source):
    """A :class:`SweepSpec` from a TOML file path or built-in name (or a dict); every
    key and value checked, naming the file and key (SweepError, ScenarioError)."""
    if isinstance(source, SweepSpec):
        return source
    if isinstance(source, dict):
        path, data, text = None, source, json.dumps(source, sort_keys=True, default=str)
    else:
        path = resolve_spec(source)
        data, text = readers.read_toml(path, "sweep spec", SweepError)
    where = _where(path)
    readers.refuse_unknown_keys(where, data, SPEC_KEYS, SweepError)
    spec = SweepSpec(path=path, scenario=_scenario_name(where, path, data), text=text)
    for key in ("stop_time", "step_size"):
        if key in data:
            setattr(spec, key, readers.number(f"{where}: {key}", data[key]))
    for key, value in readers.table(f"{where}: parameters", data.get("parameters", {})).items():
        readers.variable_name(f"{where}: parameters", key)
        spec.parameters[key] = _values_list(f"{where}: parameters {key}", [value])[0]
    if "seeds" in data:
        spec.seeds = _seeds(where, data["seeds"])
    if "use" in data:
        spec.use = _use(where, data["use"])
    _read_names(where, data, spec)
    grid = readers.table(f"{where}: [grid]", data.get("grid", {}))
    for variable, values in grid.items():
        readers.variable_name(f"{where}: [grid]", variable)
        spec.grid[variable] = _values_list(f"{where}: [grid] {variable}", values)
    random = readers.table(f"{where}: [random]", data.get("random", {}))
    if random:
        _read_random(where, random, spec)
    _check_against_scenario(where, spec)
    return spec


def _where(path):
    """A spec's file, or "sweep spec" for one given as a dict."""
    return str(path) if path else "sweep spec"


def _scenario_name(where, path, data):
    """The spec's scenario: a built-in name, or a scenario file made absolute (relative to the spec)."""
    if "scenario" not in data or not isinstance(data["scenario"], str):
        raise SweepError(f"{where}: scenario (a built-in name or a scenario file) is required")
    scenario = data["scenario"]
    if path is not None and scenario.endswith(".toml"):
        scenario = str((path.parent / scenario).resolve())
    return scenario


def _seeds(where, seeds):
    if not isinstance(seeds, list) or not seeds:
        raise SweepError(f"{where}: seeds must be a non-empty list of whole numbers")
    return [readers.whole_number(f"{where}: seeds", s, 0, SweepError) for s in seeds]


def _use(where, use):
    """The variant axis: a list of {block: variant} tables, each a valid choice of variants."""
    use = [use] if isinstance(use, dict) else use
    if not isinstance(use, list) or not use or not all(isinstance(u, dict) for u in use):
        raise SweepError(f"{where}: use must be a table or a list of tables of block = \"variant\"")
    use = [{str(k): str(v) for k, v in entry.items()} for entry in use]
    for entry in use:
        try:
            parse_use(entry)
        except VariantError as error:
            raise SweepError(f"{where}: {error}") from None
    return use


def _read_names(where, data, spec):
    """``metrics`` and ``traces``: lists of names (checked against the scenario and the systems later)."""
    for key in ("metrics", "traces"):
        if key in data:
            names = data[key]
            if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
                raise SweepError(f"{where}: {key} must be a list of names")
            setattr(spec, key, list(names))
    for target in spec.traces:
        readers.variable_name(f"{where}: traces", target)


def _read_random(where, random, spec):
    """The [random] table into ``spec``: n, seed, sampling and one :class:`Draw` per other key."""
    if "n" not in random:
        raise SweepError(f"{where}: [random] needs n, the number of draws")
    spec.n_random = readers.whole_number(f"{where}: [random] n", random["n"], 1, SweepError)
    spec.random_seed = readers.whole_number(f"{where}: [random] seed", random.get("seed", 0), 0, SweepError)
    spec.sampling = random.get("sampling", "random")
    if spec.sampling not in SAMPLINGS:
        raise SweepError(f"{where}: [random] sampling = {spec.sampling!r} is not one of "
                         f"{', '.join(SAMPLINGS)}{did_you_mean(spec.sampling, SAMPLINGS)}")
    for key, table in random.items():
        if key in RANDOM_KEYS:
            continue
        targets = tuple(t.strip() for t in key.split(","))
        for variable in targets:
            readers.variable_name(f"{where}: [random]", variable)
            if variable in spec.variables:
                raise SweepError(f"{where}: {variable} is swept twice ([grid] or [random])")
        draw = _draw(f"{where}: [random] {key}", table)
        draw.targets = targets
        spec.random[key] = draw
    if not spec.random:
        raise SweepError(f"{where}: [random] names no variable to draw")


def _check_against_scenario(where, spec):
    """The metric names the spec picks, and its times, against its scenario."""
    scenario = load_scenario(spec.scenario)
    if spec.metrics is not None:
        known = [m["name"] for m in scenario.metrics]
        for name in spec.metrics:
            if name not in known:
                raise SweepError(f"{where}: metrics: the scenario has no metric {name!r}"
                                 f"{did_you_mean(name, known)}; it has: {'; '.join(known)}")
    check_times(spec.stop_time if spec.stop_time is not None else scenario.stop_time,
                spec.step_size if spec.step_size is not None else scenario.step_size, where=where)


def _values_list(where, value):
    if not isinstance(value, list) or not value:
        raise SweepError(f"{where}: must be a non-empty list of values")
    for item in value:
        if isinstance(item, float) and not math.isfinite(item):
            raise SweepError(f"{where}: {item!r} is not finite")
        if not isinstance(item, (bool, int, float, str)):
            raise SweepError(f"{where}: {item!r} is not a number, a Boolean or a string")
    return value


def _draw(where, table):
    """A :class:`Draw` (without its targets) from ``{ uniform = [lo, hi], relative = true }`` and the like."""
    if not isinstance(table, dict):
        raise SweepError(f"{where}: must be a table such as {{ uniform = [lo, hi] }}")
    readers.refuse_unknown_keys(where, table, set(DISTRIBUTIONS) | {"relative"})
    kinds = [k for k in DISTRIBUTIONS if k in table]
    if len(kinds) != 1:
        raise SweepError(f"{where}: give exactly one of {', '.join(DISTRIBUTIONS)}")
    kind = kinds[0]
    arguments = table[kind]
    relative = table.get("relative", False)
    if not isinstance(relative, bool):
        raise SweepError(f"{where}: relative = {relative!r} must be true or false")
    if kind == "choice":
        values = list(_values_list(f"{where}: choice", arguments))
        if relative:
            values = [readers.number(f"{where}: choice (relative = true: factors)", v) for v in values]
        return Draw(kind, values, relative)
    if not isinstance(arguments, list) or len(arguments) != 2:
        raise SweepError(f"{where}: {kind} = {arguments!r} must be two numbers")
    numbers = [readers.number(f"{where}: {kind}", a) for a in arguments]
    if kind == "integers":
        numbers = [readers.whole_number(f"{where}: integers", a, -2**31, SweepError) for a in arguments]
        if not numbers[0] <= numbers[1]:
            raise SweepError(f"{where}: integers = {arguments!r} needs lo <= hi")
    if kind == "uniform" and not numbers[0] < numbers[1]:
        raise SweepError(f"{where}: uniform = {arguments!r} needs lo < hi")
    if kind == "normal" and not numbers[1] > 0:
        raise SweepError(f"{where}: normal = {arguments!r} needs a standard deviation > 0")
    return Draw(kind, numbers, relative)
