"""Sweeps and Monte Carlo studies: many runs of one scenario, on local processes or a Dask cluster.

A sweep spec (TOML) names a scenario and the runs::

    scenario = "dive"                  # built-in name or a scenario file (relative to the spec)
    stop_time = 30.0                   # optional, s
    step_size = 0.01                   # optional, s
    parameters = { "vehicle.xg" = 0.002 }   # optional: start values of every run, over the scenario's
    seeds = [1, 2, 3]                  # optional: every component's `seed` parameter, one more axis
    use = [{}, { fins = "flapping" }]  # optional: block variants, one more axis ({} = the defaults)
    metrics = ["dive: time to 90 % of 40 cm"]   # optional: which of the scenario's metrics (default all)
    traces = ["vehicle.depth"]         # optional: signals to keep per run (DIR/traces/run_<id>.csv)
    [grid]                             # the Cartesian product of these values
    "controller.K_z" = [100.0, 300.0]
    [random]                           # n draws, reproducible from seed
    n = 200
    seed = 1
    sampling = "lhs"                   # "lhs" (Latin hypercube, scipy.stats.qmc) or "random"
    "vehicle.m" = { uniform = [0.9, 1.1], relative = true }   # relative: a factor on the run's value
    "sensors.gyro_bias" = { normal = [0.0, 0.01] }
    "controller.K_r" = { choice = [0.0, 1.0] }
    "sensors.seed" = { integers = [0, 999999] }
    "vehicle.m,vehicle.volume" = { uniform = [0.9, 1.1], relative = true }   # one factor for both

A value may carry a unit (``"3 deg/cm"``, in [grid], parameters and choice
lists); it is converted to the variable's declared unit (the FMU's) before
anything runs, so rows, sweep.csv and plots hold numbers in that unit
(manifest.json's ``units`` names it). Uniform, integers and normal bounds are
numbers in the declared unit (or factors, relative = true).

Before any run and before any file is written, every name (variable, trace)
and value is checked against the built systems, with a "did you mean"; grid,
choice, uniform and integers values must lie in the variable's declared range
(a normal's mean too: a draw beyond the range is a failed row).

The runs are grid points x use x seeds x random draws. Each worker loads each
built .ssp once and reuses its FMU instances from run to run (fmi2Reset),
which gives the same rows as fresh instances; a failed run is a row with
status ``failed`` and its message, and the sweep goes on.
"""
import copy
import csv
import hashlib
import itertools
import json
import math
import os
import shutil
import signal
import tempfile
import threading
import time
import zipfile
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, as_completed, wait
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from .. import readers
from ..catalog import parse_use
from ..errors import (
    Interrupted,
    RunError,
    ScenarioError,
    SweepError,
    SweepInterrupted,
    SystemDescriptionError,
    VariantError,
    did_you_mean,
)
from ..progress import progress_reporter
from ..readers import check_times
from ..runner import api
from ..runner.outputs import now, package_version
from ..scenario.definition import load as load_scenario
from ..system.ssd import load_system
from ..system.ssv import bound_parameter_file, read_ssv

SPEC_KEYS = {"scenario", "stop_time", "step_size", "parameters", "seeds", "use", "metrics", "traces", "grid",
             "random"}
RANDOM_KEYS = {"n", "seed", "sampling"}
DISTRIBUTIONS = ("uniform", "normal", "integers", "choice")
SAMPLINGS = ("lhs", "random")
FIXED_COLUMNS = ("run_id",)
TAIL_COLUMNS = ("status", "error", "wall_time_s")
CSV_NAME = "sweep.csv"
DASK_TIMEOUT = 10.0  # s, to connect to a scheduler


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
            from scipy.stats import norm
            mean, sd = self.arguments
            return float(mean + sd * norm.ppf(min(max(u, 1e-12), 1 - 1e-12)))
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
    def digest(self):
        """SHA-256 of the spec's text: what --resume matches a sweep.csv against."""
        return hashlib.sha256(self.text.encode()).hexdigest()

    @property
    def variables(self):
        """Every swept ``component.variable``, grid first, in spec order."""
        return list(self.grid) + [t for draw in self.random.values() for t in draw.targets]


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its id, the start values it sets, the variants and the seed."""
    run_id: int
    values: tuple        # ((variable, value, relative), ...)
    use: tuple           # ((block, variant), ...)
    seed: Optional[int]

    @property
    def use_label(self):
        return " ".join(f"{b}={v}" for b, v in self.use) or "default"


@dataclass
class SweepResult:
    """One row per run (dicts keyed by :attr:`columns`), where they were written."""
    spec: SweepSpec
    columns: List[str]
    rows: List[dict]
    total: int
    out_dir: Optional[Path] = None
    files: Dict[str, Path] = field(default_factory=dict)

    def column(self, name):
        """A column as a numpy array (float where it can be)."""
        values = [row.get(name) for row in self.rows]
        try:
            return np.array([np.nan if v in (None, "") else float(v) for v in values])
        except (TypeError, ValueError):
            return np.array(values, dtype=object)

    @property
    def failed(self):
        return [row for row in self.rows if row["status"] != "ok"]


# -- the spec ------------------------------------------------------------------------------------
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


BUILTIN_DIR = Path(__file__).resolve().parent / "builtins"


def builtin_specs():
    """The built-in sweep specs' names."""
    return readers.builtin_names(BUILTIN_DIR)


def resolve_spec(name_or_path):
    """A built-in sweep name (``dive_gains``) or a path to a spec file."""
    return readers.resolve(name_or_path, BUILTIN_DIR, "sweep spec", SweepError)


def load_spec(source):
    """A :class:`SweepSpec` from a TOML file path (or a dict); every key and value
    checked, naming the file and key (SweepError, ScenarioError)."""
    if isinstance(source, SweepSpec):
        return source
    if isinstance(source, dict):
        path, data, text = None, source, json.dumps(source, sort_keys=True, default=str)
    else:
        path = resolve_spec(source)
        data, text = readers.read_toml(path, "sweep spec", SweepError)
    where = str(path) if path else "sweep spec"
    try:
        readers.refuse_unknown_keys(where, data, SPEC_KEYS)
    except ScenarioError as error:
        raise SweepError(str(error)) from None
    if "scenario" not in data or not isinstance(data["scenario"], str):
        raise SweepError(f"{where}: scenario (a built-in name or a scenario file) is required")
    scenario = data["scenario"]
    if path is not None and scenario.endswith(".toml"):
        scenario = str((path.parent / scenario).resolve())
    spec = SweepSpec(path=path, scenario=scenario, text=text)
    for key in ("stop_time", "step_size"):
        if key in data:
            setattr(spec, key, readers.number(f"{where}: {key}", data[key]))
    for key, value in readers.table(f"{where}: parameters", data.get("parameters", {})).items():
        readers.variable_name(f"{where}: parameters", key)
        spec.parameters[key] = _values_list(f"{where}: parameters {key}", [value])[0]
    if "seeds" in data:
        seeds = data["seeds"]
        if not isinstance(seeds, list) or not seeds:
            raise SweepError(f"{where}: seeds must be a non-empty list of whole numbers")
        spec.seeds = [readers.whole_number(f"{where}: seeds", s, 0, SweepError) for s in seeds]
    if "use" in data:
        use = data["use"]
        use = [use] if isinstance(use, dict) else use
        if not isinstance(use, list) or not use or not all(isinstance(u, dict) for u in use):
            raise SweepError(f"{where}: use must be a table or a list of tables of block = \"variant\"")
        for entry in use:
            try:
                parse_use({str(k): str(v) for k, v in entry.items()})
            except VariantError as error:
                raise SweepError(f"{where}: {error}") from None
        spec.use = [{str(k): str(v) for k, v in entry.items()} for entry in use]
    for key in ("metrics", "traces"):
        if key in data:
            names = data[key]
            if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
                raise SweepError(f"{where}: {key} must be a list of names")
            setattr(spec, key, list(names))
    for target in spec.traces:
        readers.variable_name(f"{where}: traces", target)
    grid = readers.table(f"{where}: [grid]", data.get("grid", {}))
    for variable, values in grid.items():
        readers.variable_name(f"{where}: [grid]", variable)
        spec.grid[variable] = _values_list(f"{where}: [grid] {variable}", values)
    random = readers.table(f"{where}: [random]", data.get("random", {}))
    if random:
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
                if variable in spec.grid or variable in spec.variables:
                    raise SweepError(f"{where}: {variable} is swept twice ([grid] or [random])")
            draw = _draw(f"{where}: [random] {key}", table)
            draw.targets = targets
            spec.random[key] = draw
        if not spec.random:
            raise SweepError(f"{where}: [random] names no variable to draw")
    scenario_object = load_scenario(spec.scenario)
    if spec.metrics is not None:
        known = [m["name"] for m in scenario_object.metrics]
        for name in spec.metrics:
            if name not in known:
                raise SweepError(f"{where}: metrics: the scenario has no metric {name!r}"
                                 f"{did_you_mean(name, known)}; it has: {'; '.join(known)}")
    check_times(spec.stop_time if spec.stop_time is not None else scenario_object.stop_time,
                spec.step_size if spec.step_size is not None else scenario_object.step_size, where=where)
    return spec


def expand(spec):
    """Every run of the spec, in a fixed order (run ids 0, 1, ...): grid points x
    use x seeds x random draws."""
    grid_points = list(itertools.product(*spec.grid.values())) if spec.grid else [()]
    draws = _random_draws(spec)
    runs = []
    for point, use, seed, draw in itertools.product(grid_points, spec.use, spec.seeds or [None], draws):
        values = tuple((v, x, False) for v, x in zip(spec.grid, point)) + draw
        runs.append(RunSpec(len(runs), values, tuple(sorted(use.items())), seed))
    return runs


def _random_draws(spec):
    if not spec.random:
        return [()]
    names = list(spec.random)
    if spec.sampling == "lhs":
        from scipy.stats import qmc
        unit = qmc.LatinHypercube(d=len(names), seed=spec.random_seed).random(spec.n_random)
    else:
        unit = np.random.default_rng(spec.random_seed).random((spec.n_random, len(names)))
    return [tuple((target, spec.random[name].transform(float(u)), spec.random[name].relative)
                  for name, u in zip(names, row) for target in spec.random[name].targets) for row in unit]


# -- the spec against the built systems -------------------------------------------------------------
def check_values(spec, scenario, systems):
    """The spec with every value checked against each of the sweep's loaded
    systems (``api._parameter_values``: names with a did-you-mean, types, declared
    ranges) and every value with a unit converted to the variable's declared unit;
    ``units`` {variable: declared unit} filled in. Checked: ``parameters`` (with the
    scenario's), each grid value, each choice, the bounds of uniform and integers,
    a normal's mean (relative draws as factors on the run's value), ``traces``
    against what the runs record, ``seeds`` against the components' seed
    parameters. SweepError naming the spec file, the key and the value."""
    where = str(spec.path) if spec.path else "sweep spec"
    checked = copy.deepcopy(spec)
    converted = {}   # (kind, key, index) -> value in the declared unit, the same in every system
    base = Runner.base_scenario(scenario, spec)
    for system in systems:
        fixed = _checked_values(system, base, base.parameters, base.sources)
        for variable in spec.parameters:
            _agree(converted, ("parameters", variable, None), fixed[variable], f"{where}: parameters {variable}")
        for variable, values in spec.grid.items():
            for i, value in enumerate(values):
                _agree(converted, ("grid", variable, i), _checked_value(system, base, variable, value,
                                                                        f"{where}: [grid]"),
                       f"{where}: [grid] {variable}")
        for key, draw in spec.random.items():
            arguments = [draw.arguments[0]] if draw.kind == "normal" else draw.arguments
            label = f"{where}: [random] {key} {draw.kind} = {draw.arguments!r}{' (relative)' if draw.relative else ''}"
            for target in draw.targets:
                for i, value in enumerate(arguments):
                    if draw.relative:
                        value *= _nominal_named(system, base, target, label)
                    value = _checked_value(system, base, target, value, label)
                    if draw.kind == "choice" and not draw.relative:
                        _agree(converted, ("random", key, i), value, f"{label}: {target}")
        for variable in spec.variables:
            _agree(checked.units, variable, _declared_unit(system, variable), f"{where}: {variable}'s unit")
        try:
            recorded = [f"{c}.{v}" for c, v in api._record_list(system, base)]
        except ScenarioError as error:
            raise SweepError(str(error)) from None
        for name in spec.traces:
            if name not in recorded:
                raise SweepError(f"{where}: traces: {name!r} is not recorded in these runs"
                                 f"{did_you_mean(name, recorded)} (`uuv-cosim show` lists the outputs)")
        if spec.seeds and not _seeded(system):
            raise SweepError(f"{where}: seeds = {spec.seeds!r}: no component of this system has a seed parameter "
                             f"(variants: {' '.join(f'{b}={v}' for b, v in api.variants_of(system).items())})")
    for (kind, key, i), value in converted.items():
        if kind == "parameters":
            checked.parameters[key] = value
        else:
            (checked.grid[key] if kind == "grid" else checked.random[key].arguments)[i] = value
    return checked


def _checked_values(system, scenario, values, sources):
    """{variable: value in its declared unit} of checked start values (SweepError)."""
    try:
        _, applied = api._parameter_values(system, scenario.parameter_set, values, sources)
    except (ScenarioError, SystemDescriptionError) as error:
        raise SweepError(str(error)) from None
    return {variable: applied[variable]["value"] for variable in values}


def _checked_value(system, scenario, variable, value, where):
    return _checked_values(system, scenario, {variable: value}, {variable: where})[variable]


def _nominal_named(system, scenario, variable, where):
    """The value a relative draw multiplies; an unknown variable named with a did-you-mean."""
    try:
        return Runner._nominal(system, scenario, variable)
    except ScenarioError as error:
        _checked_value(system, scenario, variable, 1.0, where)  # refuses an unknown name, with a did-you-mean
        raise SweepError(f"{where}: {error}") from None


def _declared_unit(system, variable):
    component, name = variable.split(".")
    declared = system.components[component].variables
    return declared[name].unit or ""


def _agree(table, key, value, where):
    """table[key] = value, refused when another system (a variant) gave another value."""
    if table.setdefault(key, value) != value:
        raise SweepError(f"{where}: {table[key]!r} in one variant of the system, {value!r} in another "
                         "(declared in different units): sweep the variants apart")


def _seeded(system):
    """The components with a ``seed`` parameter."""
    return [name for name, c in system.components.items()
            if any(v.name == "seed" and v.causality == "parameter" for v in c.model_description.modelVariables)]


# -- a worker's runs ---------------------------------------------------------------------------------
class Runner:
    """Runs of one sweep in one process: each .ssp is loaded (extracted, FMUs
    instantiated) once, and its instances are reset between runs."""

    def __init__(self, scenario, spec):
        self.scenario = scenario
        self.spec = spec
        self.systems = {}       # digest -> System
        self.executions = {}    # digest -> Execution (dropped after a failure: instantiated afresh)
        self.folder = Path(tempfile.mkdtemp(prefix="uuv_cosim_sweep_worker_"))

    def system(self, digest, ssp):
        if digest not in self.systems:
            path = Path(ssp) if isinstance(ssp, (str, Path)) else self._write(digest, ssp)
            self.systems[digest] = load_system(path, extract_dir=self.folder / digest)
        return self.systems[digest]

    def _write(self, digest, data):
        path = self.folder / f"{digest}.ssp"
        path.write_bytes(data)
        return path

    def run(self, task, ssp):
        """One run: a row of the sweep table (and its traces, if asked)."""
        run, digest = task["run"], task["digest"]
        started = time.perf_counter()
        row = {"run_id": run.run_id}
        try:
            system = self.system(digest, ssp)
            scenario = self._scenario(system, run, row)
            execution = self.executions.get(digest)
            if execution is None:
                execution = self.executions[digest] = api.new_execution(system, scenario)
            result, failure = api.execute(execution, scenario)
            if failure is not None:
                self._discard(digest)
                if isinstance(failure, Interrupted):
                    raise KeyboardInterrupt
                row.update(status="failed", error=str(failure))
            else:
                row.update(status="ok", error="")
            for metric in self.scenario.metrics:
                if self.spec.metrics is None or metric["name"] in self.spec.metrics:
                    row[metric["name"]] = result.metrics.get(metric["name"], float("nan"))
            if self.spec.traces:
                row["_trace"] = {name: result.results[name] for name in ["time"] + self.spec.traces
                                 if name in result.results.dtype.names}
        except (ScenarioError, SystemDescriptionError, VariantError, RunError) as error:
            self._discard(digest)
            row.update(status="failed", error=str(error))
        row["wall_time_s"] = time.perf_counter() - started
        return row

    @staticmethod
    def base_scenario(scenario, spec):
        """A copy of the scenario with the spec's fixed parameters: what every run starts from."""
        scenario = copy.deepcopy(scenario)
        for variable, value in spec.parameters.items():
            scenario.parameters[variable] = value
            scenario.sources[variable] = f"{spec.path or 'sweep spec'}: parameters"
        return scenario

    def _scenario(self, system, run, row):
        scenario = self.base_scenario(self.scenario, self.spec)
        for variable, value, relative in run.values:
            if relative:
                nominal = self._nominal(system, scenario, variable)
                row[variable] = value * nominal
            else:
                row[variable] = value
            scenario.parameters[variable] = row[variable]
            scenario.sources[variable] = f"sweep run {run.run_id}"
        row["use"] = run.use_label
        if run.seed is not None:
            row["seed"] = run.seed
            seeded = _seeded(system)
            if not seeded:
                raise ScenarioError(f"seeds: no component of this system has a seed parameter "
                                    f"(variants: {run.use_label})")
            for name in seeded:
                scenario.parameters[f"{name}.seed"] = run.seed
                scenario.sources[f"{name}.seed"] = f"sweep run {run.run_id} seed"
        return scenario

    @staticmethod
    def _nominal(system, scenario, variable):
        """The value a relative draw multiplies: the scenario's, else the parameter set's, else the start."""
        if variable in scenario.parameters:
            value = scenario.parameters[variable]
            if isinstance(value, str):  # with a unit
                value = _checked_value(system, scenario, variable, value, scenario.sources.get(variable, variable))
            return float(value)
        component, name = variable.split(".")
        if component not in system.components:
            raise ScenarioError(f"[random] {variable}: no component {component!r}")
        ssv = bound_parameter_file(system, component, scenario.parameter_set)
        values = read_ssv(ssv) if ssv else {}
        if name in values:
            return float(values[name])
        for v in system.components[component].model_description.modelVariables:
            if v.name == name and v.start is not None:
                return float(v.start)
        raise ScenarioError(f"[random] {variable}: no value to scale (relative = true)")

    def _discard(self, digest):
        execution = self.executions.pop(digest, None)
        if execution is not None:
            execution.terminate()

    def close(self):
        for digest in list(self.executions):
            self._discard(digest)
        shutil.rmtree(self.folder, ignore_errors=True)


_worker = threading.local()  # one Runner per worker thread (Dask workers may run several threads)


def _ignore_interrupts():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool_initializer(scenario, spec):
    _ignore_interrupts()  # Ctrl-C is the parent's: it keeps the finished rows
    _worker.runner = Runner(scenario, spec)


def _pool_task(task):
    return _worker.runner.run(task, task["ssp"])


def _dask_task(task, scenario, spec, ssp_bytes):
    runner = getattr(_worker, "runners", {}).get(task["sweep"])
    if runner is None:
        _worker.runners = getattr(_worker, "runners", {})
        runner = _worker.runners[task["sweep"]] = Runner(scenario, spec)
    return runner.run(task, ssp_bytes)


# -- the sweep ----------------------------------------------------------------------------------------
def _digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def _fmu_checksums(ssp):
    with zipfile.ZipFile(ssp) as archive:
        return {name: hashlib.sha256(archive.read(name)).hexdigest()
                for name in sorted(archive.namelist()) if name.endswith(".fmu")}


def _read_rows(path):
    with open(path, newline="", encoding="utf-8") as file:
        return list(csv.DictReader(file))


def sweep(spec, workers=None, client=None, out_dir=None, resume=False, overwrite=False, progress=False,
          names=("out_dir", "workers", "client")):
    """Run every run of a sweep spec; returns a :class:`SweepResult`.

    spec      a SweepSpec, a path to a TOML spec or a dict of the same keys
    workers   local worker processes, a whole number >= 1 (default: one per core;
              1 runs in this process)
    client    a dask.distributed Client, or a scheduler address, to run on instead
    out_dir   where sweep.csv, manifest.json, traces/ and plots go; None: nowhere
    resume    skip the runs already in out_dir/sweep.csv (same spec only)
    overwrite replace an earlier sweep's files in out_dir (else they are refused)
    progress  a progress bar on stderr (runs done, failures, time left)
    names     what the caller calls out_dir, workers and client in its messages
              (the CLI: --out, --workers, --dask)

    Everything is checked before any run starts and before any file is written
    (SweepError, OutputError, ScenarioError, VariantError): the spec, then the
    arguments, the output folder, the Dask scheduler (connected to), and the
    spec's names and values against the built systems (:func:`check_values`).
    A failed run is a row with status "failed"; Ctrl-C raises SweepInterrupted
    with every finished row (already on disk when out_dir is given).
    """
    spec = load_spec(spec)
    scenario = load_scenario(spec.scenario)
    if spec.stop_time is not None:
        scenario.stop_time = spec.stop_time
    if spec.step_size is not None:
        scenario.step_size = spec.step_size
    if workers is not None:
        readers.whole_number(names[1], workers, 1, SweepError)
    done_rows = []
    if out_dir is not None:
        out_dir = Path(out_dir)
        api.check_output_folder(out_dir, names[0])
        done_rows = _previous_rows(out_dir, spec, resume, overwrite)
    client, own_client = _connect(client, names[2])
    try:
        with tempfile.TemporaryDirectory(prefix="uuv_cosim_sweep_") as tmp:
            ssps = {}
            for use in spec.use:
                key = tuple(sorted(use.items()))
                ssps[key] = api.build(Path(tmp) / f"build_{len(ssps)}", use=use)
            spec = check_values(spec, scenario, [load_system(path, extract_dir=Path(tmp) / f"check_{i}")
                                                 for i, path in enumerate(ssps.values())])
            return _run_all(spec, scenario, ssps, workers, client, out_dir, done_rows, progress, names[0])
    finally:
        if own_client:
            client.close()


def _run_all(spec, scenario, ssps, workers, client, out_dir, done_rows, progress, out_name):
    """The runs of a checked spec not among done_rows, their rows written to out_dir as they finish."""
    runs = expand(spec)
    metric_names = [m["name"] for m in scenario.metrics if spec.metrics is None or m["name"] in spec.metrics]
    extra = (["use"] if len(spec.use) > 1 or spec.use != [{}] else []) + (["seed"] if spec.seeds else [])
    columns = list(FIXED_COLUMNS) + spec.variables + extra + metric_names + list(TAIL_COLUMNS)
    done_ids = {int(row["run_id"]) for row in done_rows}
    pending = [run for run in runs if run.run_id not in done_ids]
    result = SweepResult(spec, columns, list(done_rows), len(runs), out_dir)
    digests = {key: _digest(path) for key, path in ssps.items()}
    writer = None
    if out_dir is not None:
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise SweepError(f"{out_name} {out_dir}: cannot create the folder ({error.strerror or error})") from None
        units = dict(spec.units, **{m["name"]: m.get("unit", "") for m in scenario.metrics
                                    if m["name"] in metric_names})
        _write_manifest(out_dir, spec, ssps, digests, len(runs), units)
        writer = _RowWriter(out_dir / CSV_NAME, columns, append=bool(done_rows))
    tasks = [{"run": run, "digest": digests[run.use], "ssp": str(ssps[run.use]), "sweep": spec.text}
             for run in pending]
    report = progress_reporter("run", enabled=progress, initial=len(done_rows))
    try:
        for row in _execute(tasks, scenario, spec, workers, client, ssps):
            trace = row.pop("_trace", None)
            if trace is not None and out_dir is not None:
                _write_trace(out_dir, row["run_id"], trace)
            result.rows.append(row)
            if writer:
                writer.write(row)
            if report:
                report.postfix["failed"] = len(result.failed)
                report(len(result.rows), len(runs))
    except KeyboardInterrupt:
        raise SweepInterrupted(_finish(result, writer)) from None
    finally:
        if report:
            report.close()
    return _finish(result, writer, plots=True)


def _connect(client, name):
    """(a dask.distributed Client or None, whether this sweep opened it): a scheduler
    address is connected to here, before anything is written."""
    if not isinstance(client, str):
        return client, False
    try:
        from distributed import Client
    except ImportError:
        raise SweepError(f"{name}: a Dask cluster needs dask.distributed: pip install \"uuv-cosim[dask]\"") from None
    try:
        return Client(client, timeout=DASK_TIMEOUT), True
    except (OSError, ValueError, TypeError) as error:
        raise SweepError(f"{name} {client}: cannot reach the scheduler ({error})") from None


def _finish(result, writer, plots=False):
    """Sort the rows by run id and write sweep.csv once more in that order (it was
    appended to as the runs finished)."""
    result.rows.sort(key=lambda row: int(row["run_id"]))
    if writer:
        writer.close()
        _write_rows(writer.path, result.columns, result.rows)
        result.files["csv"] = writer.path
        result.files["manifest"] = result.out_dir / "manifest.json"
        if plots and result.rows:
            from .plots import plot_sweep
            result.files.update(plot_sweep(result, result.out_dir))
    return result


def _previous_rows(out_dir, spec, resume, overwrite):
    csv_path, manifest = out_dir / CSV_NAME, out_dir / "manifest.json"
    if not csv_path.exists():
        return []
    if resume:
        try:
            recorded = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise SweepError(f"--resume: {manifest} is missing or unreadable, so {csv_path} cannot be "
                             "matched to this spec") from None
        if recorded.get("spec_sha256") != spec.digest:
            raise SweepError(f"--resume: {csv_path} comes from another spec (manifest {manifest}); "
                             "use another --out, or --overwrite to start afresh")
        return [row for row in _read_rows(csv_path) if row.get("status") in ("ok", "failed")]
    if not overwrite:
        raise SweepError(f"{csv_path} exists (an earlier sweep): use --resume to finish it, "
                         "--overwrite to replace it, or another --out")
    return []


def _execute(tasks, scenario, spec, workers, client, ssps):
    """Rows as the runs finish, from this process, a process pool or a Dask cluster."""
    if not tasks:
        return
    if client is not None:
        yield from _execute_dask(tasks, scenario, spec, client, ssps)
        return
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        runner = Runner(scenario, spec)
        try:
            for task in tasks:
                yield runner.run(task, task["ssp"])
        finally:
            runner.close()
        return
    pool = ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=_pool_context(),
                               initializer=_pool_initializer, initargs=(scenario, spec))
    futures = {pool.submit(_pool_task, task) for task in tasks}
    try:
        while futures:
            finished, futures = wait(futures, return_when=FIRST_COMPLETED)
            for future in finished:
                yield future.result()
    finally:
        for future in futures:
            future.cancel()
        pool.shutdown(wait=not futures, cancel_futures=True)


def _pool_context():
    """forkserver: workers start from a clean process, not a copy of one that may
    hold FMUs. It re-imports the main script in each worker, which a script read
    from stdin (``python - < study.py``) cannot give: fork then."""
    import sys
    main_file = getattr(sys.modules.get("__main__"), "__file__", None)
    if main_file is not None and not Path(main_file).is_file():
        return get_context("fork")
    return get_context("forkserver")


def map_in_processes(function, items, workers=None, costs=None, progress=None):
    """``[function(item) for item in items]`` on local worker processes (forkserver,
    Ctrl-C left to this process); in this process when workers is 1.

    costs     an estimate of each item's cost (any unit), or None: the items start
              costliest first, so that the last to finish is a short one
    progress  callable(done, total) after each item, or None
    """
    items = list(items)
    workers = min(workers or os.cpu_count() or 1, len(items) or 1)
    order = sorted(range(len(items)), key=lambda i: -costs[i]) if costs else range(len(items))
    results = [None] * len(items)
    if workers == 1:
        for done, i in enumerate(order, 1):
            results[i] = function(items[i])
            if progress:
                progress(done, len(items))
        return results
    with ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context(),
                             initializer=_ignore_interrupts) as pool:
        futures = {pool.submit(function, items[i]): i for i in order}  # started in this order
        try:
            for done, future in enumerate(as_completed(futures), 1):
                results[futures[future]] = future.result()
                if progress:
                    progress(done, len(items))
        finally:
            for future in futures:
                future.cancel()
    return results


def _execute_dask(tasks, scenario, spec, client, ssps):
    from distributed import as_completed
    # the .ssp travels as bytes: the workers need not share a file system with us
    data = {key: client.scatter(Path(path).read_bytes(), broadcast=True) for key, path in ssps.items()}
    futures = [client.submit(_dask_task, task, scenario, spec, data[task["run"].use], pure=False)
               for task in tasks]
    try:
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.cancel(futures)


class _RowWriter:
    """Appends each finished row to sweep.csv at once, so an interrupt loses none."""

    def __init__(self, path, columns, append):
        self.path = path
        self.columns = columns
        self.file = open(path, "a" if append else "w", newline="", encoding="utf-8")
        self.writer = csv.DictWriter(self.file, fieldnames=columns, extrasaction="ignore")
        if not append:
            self.writer.writeheader()
            self.file.flush()

    def write(self, row):
        self.writer.writerow({k: _cell(v) for k, v in row.items()})
        self.file.flush()

    def close(self):
        if not self.file.closed:
            self.file.close()


def _cell(value):
    if isinstance(value, float):
        return repr(value)
    return value


def _write_rows(path, columns, rows):
    with open(path, "w", newline="", encoding="utf-8") as file:
        writer = csv.DictWriter(file, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows({k: _cell(v) for k, v in row.items()} for row in rows)


def _write_trace(out_dir, run_id, trace):
    folder = out_dir / "traces"
    folder.mkdir(exist_ok=True)
    names = list(trace)
    with open(folder / f"run_{run_id:04d}.csv", "w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(names)
        writer.writerows(zip(*(trace[n].tolist() for n in names)))


def _write_manifest(out_dir, spec, ssps, digests, total, units):
    manifest = {
        "spec_file": str(spec.path) if spec.path else None,
        "spec": spec.text,
        "spec_sha256": spec.digest,
        "runs": total,
        "units": units,   # sweep.csv column -> unit: swept values in the variables' declared units
        "package_version": package_version(),
        "started": now(),
        "systems": [{"use": dict(key), "ssp_sha256_16": digests[key], "fmus": _fmu_checksums(path)}
                    for key, path in ssps.items()],
    }
    (out_dir / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
