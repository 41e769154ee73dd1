"""Sweeps and Monte Carlo studies: many runs of one scenario, on local processes or a Dask cluster.

:func:`sweep` is the orchestration; each step is a module of this package:

    spec.py        the TOML spec (every key in its docstring), read and checked
    validation.py  its names and values against the built systems, before any run or file
    expansion.py   the runs: grid points x use x seeds x random draws
    run_setup.py   what each run starts from
    workers.py     the Runner of each worker, the process pool (the one helper) and Dask
    results.py     SweepResult and the files: sweep.csv, manifest.json, traces/
    plots.py       the plots next to sweep.csv
"""
import dataclasses
import signal
import tempfile
import warnings as python_warnings
from contextlib import closing
from pathlib import Path

from .. import readers
from ..errors import ScenarioWarning, SweepError, SweepInterrupted, SweepStopped
from ..progress import progress_reporter
from ..runner.checks import late_changes
from ..runner.outputs import check_output_folder
from ..scenario.definition import load as load_scenario
from ..system.cache import cached_build
from ..system.ssd import load_system
from .expansion import expand
from .results import (
    CSV_NAME,
    RowWriter,
    SweepResult,
    finish,
    previous_rows,
    sweep_columns,
    write_manifest,
    write_trace,
)
from .spec import load_spec
from .validation import check_values
from .workers import ClusterLost, dask_connection, local_workers, run_tasks


def sweep(spec, workers=None, client=None, out_dir=None, resume=False, overwrite=False, progress=False,
          names=("out_dir", "workers", "client"), rebuild=False):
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
    rebuild   build every system afresh, not from the build cache (cosim/system/cache.py)

    Everything is checked before any run starts and before any file is written
    (SweepError, OutputError, ScenarioError, VariantError): the spec, then the
    arguments, the output folder, the Dask scheduler (connected to), and the
    spec's names and values against the built systems (:func:`check_values`).
    A failed run is a row with status "failed"; Ctrl-C raises SweepInterrupted
    with every finished row (already on disk when out_dir is given); a file that
    cannot be written (a full disk) or a lost Dask scheduler stops the sweep with
    SweepStopped, which names the file or the address and holds the finished
    rows (on disk, whole).
    """
    spec = load_spec(spec)
    scenario = _scenario(spec)
    spec = _with_scenario_variants(spec, scenario)
    if workers is not None:
        readers.whole_number(names[1], workers, 1, SweepError)
    done_rows, total = [], len(expand(spec))
    if out_dir is not None:
        out_dir = Path(out_dir)
        check_output_folder(out_dir, names[0])
        done_rows = previous_rows(out_dir, spec, total, resume, overwrite)
    with dask_connection(client, names[2]) as client, \
            tempfile.TemporaryDirectory(prefix="uuv_cosim_sweep_") as tmp, \
            local_workers(workers if client is None else 1, total - len(done_rows)) as pool:
        builds = _build_systems(spec, Path(tmp), rebuild)
        systems = {key: load_system(build.ssp, digest=build.ssp_sha256) for key, build in builds.items()}
        spec = check_values(spec, scenario, list(systems.values()))
        for message in late_changes(scenario):  # as a run warns of them, once the spec is known to be good
            python_warnings.warn(message, ScenarioWarning, stacklevel=2)
        return _run_all(spec, scenario, builds, systems, pool, client, out_dir, done_rows, progress, names[0],
                        Path(tmp))


def _scenario(spec):
    """The spec's scenario, with the spec's stop time and step size."""
    scenario = load_scenario(spec.scenario)
    if spec.stop_time is not None:
        scenario.stop_time = spec.stop_time
    if spec.step_size is not None:
        scenario.step_size = spec.step_size
    return scenario


def _with_scenario_variants(spec, scenario):
    """The spec with its scenario's own variants (the scenario file's ``use``) under each
    of its variant choices, as `uuv-cosim run` runs the scenario: a spec's choice of a
    block's variant wins over the scenario's."""
    if not scenario.use:
        return spec
    return dataclasses.replace(spec, use=[{**scenario.use, **use} for use in spec.use])


def _build_systems(spec, folder, rebuild=False):
    """{use key ((block, variant), ...): :class:`cosim.system.cache.Build`} of each variant
    choice the spec sweeps."""
    builds = {}
    for use in spec.use:
        builds[tuple(sorted(use.items()))] = cached_build(folder / f"build_{len(builds)}", use=use, rebuild=rebuild)
    return builds


def _run_all(spec, scenario, builds, systems, pool, client, out_dir, done_rows, progress, out_name, scratch):
    """The runs of a checked spec not among done_rows, on the ``builds`` of
    :func:`_build_systems` (``systems``: each loaded), their rows written to out_dir as they
    finish; ``scratch``: the sweep's temporary folder, for the local workers' own files."""
    ssps = {key: build.ssp for key, build in builds.items()}
    runs = expand(spec)
    metric_names = [m["name"] for m in scenario.metrics if spec.metrics is None or m["name"] in spec.metrics]
    result = SweepResult(spec, sweep_columns(spec, metric_names), list(done_rows), len(runs), out_dir)
    digests = {key: build.ssp_sha256 for key, build in builds.items()}  # a worker loads its system by it
    writer = None
    if out_dir is not None:
        units = dict(spec.units, **{m["name"]: m.get("unit", "") for m in scenario.metrics
                                    if m["name"] in metric_names})
        writer = _start_output(out_dir, out_name, result, builds, systems, digests, units)
    done_ids = {int(row["run_id"]) for row in done_rows}
    tasks = [{"run": run, "digest": digests[run.use], "ssp": str(ssps[run.use]), "sweep": spec.text}
             for run in runs if run.run_id not in done_ids]
    try:
        with closing(run_tasks(tasks, scenario, spec, client=client, ssps=ssps, scratch=scratch, pool=pool)) as rows:
            _collect(rows, result, writer, progress)
    except KeyboardInterrupt as stop:
        raise SweepInterrupted(_finish_stopped(result, writer), getattr(stop, "signum", signal.SIGINT)) from None
    except ClusterLost as lost:
        raise SweepStopped(f"{lost}; {_kept(_finish_stopped(result, writer))}", result) from None
    except OSError as error:
        if out_dir is None:
            raise
        _finish_stopped(result, writer)
        raise SweepStopped(f"{error.filename or out_dir}: cannot write ({error.strerror or error}); "
                           f"{_kept(result)}", result) from None
    return finish(result, writer, plots=True)


def _kept(result):
    where = f", kept in {result.out_dir / CSV_NAME} (--resume finishes it)" if result.out_dir is not None else ""
    return f"the sweep stopped after {len(result.rows)} of {result.total} runs{where}"


def _finish_stopped(result, writer):
    """finish() of a sweep that stops early: when sorting sweep.csv cannot be written
    either (a full disk), the file as appended (whole rows) stays."""
    try:
        return finish(result, writer)
    except OSError:
        return result


def _start_output(out_dir, out_name, result, builds, systems, digests, units):
    """The output folder with its manifest.json, and the writer of its sweep.csv
    (appended to when resuming)."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise SweepError(f"{out_name} {out_dir}: cannot create the folder ({error.strerror or error})") from None
    write_manifest(out_dir, result.spec, builds, systems, digests, result.total, units)
    return RowWriter(out_dir / CSV_NAME, result.columns, append=bool(result.rows))


def _collect(rows, result, writer, progress):
    """Each finished row into the result, sweep.csv and its trace file, with a progress bar."""
    report = progress_reporter("run", enabled=progress, initial=len(result.rows), lines_when_piped=True)
    try:
        for row in rows:
            trace = row.pop("_trace", None)
            if trace is not None and result.out_dir is not None:
                write_trace(result.out_dir, row["run_id"], trace)
            result.rows.append(row)
            if writer:
                writer.write(row)
            if report:
                report.postfix["failed"] = len(result.failed)
                report(len(result.rows), result.total)
    finally:
        if report:
            report.close()
