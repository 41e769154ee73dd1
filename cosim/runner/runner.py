"""Running a scenario: :func:`run` (the API behind ``cosim.run`` and ``uuv-cosim run``)
checks every argument once, under the names its caller gives them, builds or loads
the system and writes the outputs; :func:`execute` runs a checked scenario on an
:class:`Execution`, which a sweep reuses from run to run.

    >>> import cosim
    >>> result = cosim.run("dive", overrides={"controller.K_z": 200.0})
    >>> result.results["vehicle.depth"][-1]
"""
import contextlib
import math
import signal
import tempfile
import threading
import time
import warnings as python_warnings
from pathlib import Path

from ..catalog import parse_fmi, parse_use, use_table
from ..errors import STOP_SIGNALS, Interrupted, RunError, ScenarioError, ScenarioWarning, VariantError, did_you_mean
from ..master.algorithms import GaussSeidel, Jacobi
from ..master.execution import Execution
from ..master.manipulators import Schedule
from ..master.observers import Recorder
from ..progress import progress_reporter
from ..readers import check_times, variable_name
from ..scenario.definition import ALGORITHMS, Scenario, for_run, load, start_value_lookup
from ..scenario.metrics import evaluate_metrics
from ..scenario.mission import set_mission
from ..system.cache import cached_build
from ..system.ssd import load_system
from .budget import check_disk_space, record_interval_steps
from .checks import check_plot_panels, check_targets, late_changes, record_list
from .outputs import check_format, check_output_folder, now, refuse_links, write_outputs
from .results import RunResult, fmu_checksums, recorded_descriptions, recorded_units, variants_of
from .single_fmu import refuse_system_choices, run_on_fmu
from .start_values import check_parameter_set, start_values

# what run()'s messages call its arguments unless the caller names them (the CLI gives its flags);
# "build" is how the caller builds a system with variants, named when they come too late for one
ARGUMENT_NAMES = {"stop_time": "stop_time", "step_size": "step_size", "algorithm": "algorithm",
                  "parameter_set": "parameter_set", "out_dir": "out_dir", "data_format": "data_format",
                  "ssp": "ssp", "use": "use", "build": "cosim.build(use=...)", "output_interval": "output_interval",
                  "fmi": "fmi", "fmu": "fmu", "waypoints": "waypoints"}


def run(scenario="dive", overrides=None, stop_time=None, step_size=None, algorithm=None,
        ssp=None, use=None, out_dir=None, progress=False, write_files=True, overwrite=False,
        parameter_set=None, data_format="csv", plot_panels=None, fmi=None, names=None, output_interval=None,
        fmu=None, waypoints=None, rebuild=False):
    """Run a scenario and return a :class:`RunResult`.

    scenario   built-in name ("dive", ...), path to a .toml file, or a Scenario
    overrides  {"component.variable": value} start values (None: the scenario's)
    stop_time  s; None: the scenario's
    step_size  s, communication step; None: the scenario's
    output_interval  s between recorded rows, a whole number of steps (as fmpy's
               ``output_interval``); None: the scenario's ``[record] interval`` (in steps)
    algorithm  "gauss-seidel" or "jacobi"; None: the scenario's
    ssp        path of a built .ssp or an SSD; None: the system built, or taken from the
               build cache when nothing that goes into it changed (cosim/system/cache.py)
    rebuild    build afresh even when the build cache holds the system (only when ssp is None)
    fmu        path of one FMU that is the whole system (Gen2Uuv.fmu of ``uuv-cosim build
               --system-fmu``) to run instead of a .ssp: its variables are the scenario's
               (``vehicle.depth``); the algorithm and step must be the container's own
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
    waypoints  a mission for the waypoint guidance, replacing the scenario's [[waypoint]]s:
               [{"north": 10, "east": 0, "depth": "50 cm", "speed": 0.3}, ...] or
               [(north, east, depth, speed), ...] in SI (cosim.scenario.mission)
    names      {argument: what the caller calls it} for the messages (keys of
               ARGUMENT_NAMES; the CLI gives its flags, {"stop_time": "--stop-time"})

    Every input is checked before the run (ScenarioError, SystemDescriptionError,
    VariantError, OutputError), and the disk space the rows will take against
    what is free (OutputError naming the flags that record fewer). The rows stream
    to a temporary file as the run goes; ``results`` holds them in memory up to
    64 MiB and maps that file (read back lazily) beyond. A run that stops early (an FMU error, a
    non-finite output) still writes what it recorded and raises RunError with
    ``.results`` set; Ctrl-C stops it at the next communication point and
    raises :class:`Interrupted` (a RunError) the same way; so do SIGTERM and
    SIGHUP (``.signum`` says which).
    """
    names = {**ARGUMENT_NAMES, **(names or {})}
    scenario = _with_arguments(scenario, overrides, stop_time, step_size, algorithm, parameter_set, names)
    if waypoints is not None:
        set_mission(scenario, waypoints, names["waypoints"])
    if output_interval is not None:
        scenario.record_interval = record_interval_steps(output_interval, scenario.step_size,
                                                         names["output_interval"])
    writes = out_dir is not None and write_files
    if writes:
        check_output_folder(out_dir, names["out_dir"])
        check_format(data_format, names["data_format"])
        if overwrite:
            refuse_links(out_dir, scenario.name, data_format, names["out_dir"])
    check_parameter_set(scenario.parameter_set, names["parameter_set"] if parameter_set is not None
                        else str(scenario.path))
    if fmu is None:
        choices, versions = _what_to_build(scenario, ssp, use, fmi, names)
    else:
        refuse_system_choices(fmu, scenario, ssp, use, fmi, names)
    late = late_changes(scenario)
    for message in late:
        python_warnings.warn(message, ScenarioWarning, stacklevel=2)
    space = {"out_dir": Path(out_dir) if writes else None, "data_format": data_format, "names": names}
    if fmu is None:
        result, failure = _run_on_a_fresh_system(scenario, ssp, choices, versions, plot_panels, progress, space,
                                                 rebuild)
    else:
        given = [name for name, value in (("algorithm", algorithm), ("step_size", step_size)) if value is not None]
        result, failure = run_on_fmu(fmu, scenario, execute, names, given, plot_panels, progress, space)
    result.warnings[:0] = late
    if writes:
        result.files = write_outputs(result, Path(out_dir), overwrite, data_format, plot_panels)
    if isinstance(failure, Interrupted):
        raise Interrupted(failure.time, result, failure.signum)
    if failure is not None:
        raise RunError(str(failure), result)
    return result


def _with_arguments(scenario, overrides, stop_time, step_size, algorithm, parameter_set, names):
    """The scenario (loaded if named) with run()'s arguments on top, its times checked."""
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
            raise ScenarioError(f"{names['algorithm']} {algorithm!r} is not gauss-seidel or jacobi"
                                f"{did_you_mean(algorithm, ALGORITHMS)}")
        scenario.algorithm = algorithm
    # a time is named as the caller gave it, or as the scenario file's key
    check_times(scenario.stop_time, scenario.step_size, scenario.record_interval,
                names=(names["stop_time"] if stop_time is not None else "stop_time",
                       names["step_size"] if step_size is not None else "step_size", "[record] interval"),
                where=str(scenario.path) if stop_time is None and step_size is None else "")
    scenario.stop_time, scenario.step_size = float(scenario.stop_time), float(scenario.step_size)
    return scenario


def _what_to_build(scenario, ssp, use, fmi, names):
    """(variant choices, FMI versions) of the system to build; refused for a built ``ssp``."""
    if ssp is not None and use:
        raise VariantError(f"{names['use']} cannot apply to a built {names['ssp']}: "
                           f"choose the variants when building ({names['build']})")
    if ssp is not None and scenario.use:
        raise VariantError("variants (use, --use) cannot apply to a built system (ssp, --ssp): "
                           "choose them when building")
    if ssp is not None and fmi is not None:
        raise VariantError("an FMI version (fmi, --fmi) cannot apply to a built system (ssp, --ssp): "
                           "choose it when building")
    if scenario.use:
        try:
            parse_use(scenario.use)
        except VariantError as error:
            raise VariantError(f"{scenario.path}: {error}") from None
    return {**scenario.use, **use_table(use)}, parse_fmi(fmi)


def _run_on_a_fresh_system(scenario, ssp, choices, versions, plot_panels, progress, space, rebuild=False):
    """execute() on the system built (or the ``ssp`` loaded) into a temporary folder,
    its output size checked against the free disk space (``space``: the arguments
    of :func:`check_disk_space` but the scenario and the columns)."""
    with tempfile.TemporaryDirectory(prefix="uuv_cosim_run_") as tmp:
        tmp = Path(tmp)
        built = None if ssp is not None else cached_build(tmp / "build", choices, versions, rebuild=rebuild)
        system = load_system(ssp) if ssp is not None else load_system(built.ssp, digest=built.ssp_sha256)
        if plot_panels:
            check_plot_panels(system, scenario, plot_panels)
        execution = new_execution(system, scenario)
        try:
            result, failure = execute(execution, scenario, progress=progress, space=space)
            result.build = built.provenance() if built else {"ssp": str(ssp)}
            return result, failure
        finally:
            execution.terminate()


def new_execution(system, scenario):
    """An Execution of ``system`` stepping as the scenario says (not yet instantiated)."""
    return Execution(system, Jacobi() if scenario.algorithm == "jacobi" else GaussSeidel())


def execute(execution, scenario, progress=False, space=None):
    """Run a checked scenario on ``execution``: (RunResult, the RunError that stopped
    it or None). A fresh execution is instantiated; one that ran before is reset
    (fmi2Reset) and reused, which gives the same result as fresh instances
    (tests/test_sweep.py) without extracting or loading the FMUs again. ``space``:
    {out_dir, data_format, names}, to refuse (OutputError) rows that will not fit
    on the disk, before the first step."""
    system = execution.system
    started, clock = now(), time.perf_counter()
    parameters, applied = start_values(system, scenario.parameter_set, scenario.parameters, scenario.sources)
    check_targets(system, scenario)
    # the description and the metrics' targets follow the values this run starts from
    scenario = for_run(scenario, start_value_lookup(
        parameters, lambda component, variable: system.components[component].variables[variable].unit or ""))
    variables = record_list(system, scenario)
    if space is not None:  # {out_dir, data_format, names}: the rows checked against the free disk space
        check_disk_space(scenario, 1 + len(variables), **space)
    recorder = Recorder(variables, scenario.record_interval)
    execution.observers[:] = [recorder]
    execution.manipulators[:] = [Schedule(scenario.schedule)]
    failure = None
    execution.clear_stop_request()  # before the handlers can ask: a reset must not forget a signal
    try:
        with stop_on_interrupt(execution) as received:
            _step_through(execution, scenario, parameters, progress)
        if received:  # after the last step: the run is whole, and the caller stops all the same
            failure = Interrupted(execution.time, signum=received[0])
    except RunError as stopped:
        failure = Interrupted(stopped.time, signum=received[0]) if isinstance(stopped, Interrupted) and received \
            else stopped
    warnings = [message for slave in execution.slaves.values() for status, message in slave.log if status == 1]
    result = RunResult(scenario, recorder.results(), error=None if failure is None else str(failure),
                       warnings=warnings, overrides=applied, units=recorded_units(system, variables),
                       descriptions=recorded_descriptions(system, variables),
                       variants=variants_of(system), fmus=fmu_checksums(system), started=started)
    if len(result.results) > 1:  # after a stop too: what the recorded rows cover is valid
        result.metrics, result.metric_notes = evaluate_metrics(scenario, result.results)
    result.wall_time_s = time.perf_counter() - clock
    return result, failure


def _step_through(execution, scenario, parameters, progress):
    """Instantiate (or reset), set the start values, initialize and step to the stop time."""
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


# the signals that stop a run at its next communication point, its rows kept: Ctrl-C, kill, a closed terminal


@contextlib.contextmanager
def stop_on_interrupt(execution):
    """While the block runs, Ctrl-C (SIGINT), SIGTERM and SIGHUP ask ``execution`` to
    stop at its next communication point instead of raising wherever Python happens
    to be, possibly inside an FMU's code (pythonfmu FMUs share this interpreter).
    Yields a list that then holds the signal's number. A second signal gets the
    handlers from before (Ctrl-C: KeyboardInterrupt at once). Only in the main
    thread (Python's rule)."""
    received = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return
    previous = {signum: signal.getsignal(signum) for signum in STOP_SIGNALS}

    def handler(signum, frame):
        received.append(signum)
        execution.request_stop()
        for number, action in previous.items():
            signal.signal(number, action)

    for signum in STOP_SIGNALS:
        signal.signal(signum, handler)
    try:
        yield received
    finally:
        for signum, action in previous.items():
            signal.signal(signum, action)
