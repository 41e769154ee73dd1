"""Where a sweep's runs execute: the :class:`Runner` of each worker, and the
process pool and Dask plumbing that feed it.

The local worker processes are :mod:`cosim.study.pool`'s :class:`WorkerPool`,
whose forkserver starts (:func:`local_workers`) before the sweep builds its
systems; the workers are warm before the first run: each loads every built .ssp and instantiates its FMUs
once, in the pool's warm-up, and reuses the instances from run to run
(fmi2Reset), which gives the same rows as fresh instances; a failed run is a
row with status ``failed`` and its message, and the sweep goes on.
"""
import logging
import os
import shutil
import signal
import tempfile
import threading
import time
from contextlib import closing, contextmanager
from pathlib import Path

from ..errors import Interrupted, RunError, ScenarioError, SweepError, SystemDescriptionError, Terminated, VariantError
from ..runner.runner import execute, new_execution
from ..system.ssd import load_system
from .pool import started_pool
from .run_setup import run_scenario

DASK_TIMEOUT = 10.0  # s, to connect to a scheduler
# the client's loggers that print a lost scheduler's tracebacks (reconnection attempts; the
# batched comm's INFO "Batched Comm Closed" with its traceback): quiet while a sweep's client is open
QUIET_LOGS = ("distributed.client", "distributed.batched")


class Runner:
    """Runs of one sweep in one process: each .ssp is loaded (its FMUs instantiated)
    once, and its instances are reset between runs."""

    def __init__(self, scenario, spec, scratch=None):
        self.scenario = scenario
        self.spec = spec
        self.systems = {}       # digest -> System
        self.executions = {}    # digest -> Execution (dropped after a failure: instantiated afresh)
        # in the sweep's own temporary folder when local: removed with it, also after a killed worker
        self.folder = Path(tempfile.mkdtemp(prefix="uuv_cosim_sweep_worker_", dir=scratch))

    def system(self, digest, ssp):
        """The loaded system of a .ssp (a path, or its bytes from a Dask scheduler) whose
        SHA-256 is ``digest``."""
        if digest not in self.systems:
            path = Path(ssp) if isinstance(ssp, (str, Path)) else self._write(digest, ssp)
            self.systems[digest] = load_system(path, digest=digest)
        return self.systems[digest]

    def warm(self, systems):
        """Load each system ({digest: .ssp path}) and instantiate its FMUs, before any run."""
        for digest, ssp in systems.items():
            if digest in self.executions:
                continue
            try:
                execution = self.executions[digest] = new_execution(self.system(digest, ssp), self.scenario)
                execution.instantiate()
            except (SystemDescriptionError, RunError):  # the first run of it fails again, as its row
                self._discard(digest)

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
            scenario = run_scenario(system, self.scenario, self.spec, run, row)
            execution = self.executions.get(digest)
            if execution is None:
                execution = self.executions[digest] = new_execution(system, scenario)
            result, failure = execute(execution, scenario)
            if failure is not None:
                self._discard(digest)
                if isinstance(failure, Interrupted):  # the signal that stopped the run stops the sweep
                    raise KeyboardInterrupt if failure.signum == signal.SIGINT else Terminated(failure.signum)
            self._fill_row(row, result, failure)
        except (ScenarioError, SystemDescriptionError, VariantError, RunError) as error:
            self._discard(digest)
            row.update(status="failed", error=str(error))
        row["wall_time_s"] = time.perf_counter() - started
        return row

    def _fill_row(self, row, result, failure):
        """The run's status, the spec's metrics and its traces into ``row``."""
        if failure is None:
            row.update(status="ok", error="")
        else:
            row.update(status="failed", error=str(failure))
        picked = [m["name"] for m in self.scenario.metrics
                  if self.spec.metrics is None or m["name"] in self.spec.metrics]
        for name in picked:
            row[name] = result.metrics.get(name, float("nan"))
        row["notes"] = "; ".join(f"{name}: {result.metric_notes[name]}" for name in picked
                                 if name in result.metric_notes)
        if self.spec.traces:
            row["_trace"] = {name: result.results[name] for name in ["time"] + self.spec.traces
                             if name in result.results.dtype.names}

    def _discard(self, digest):
        execution = self.executions.pop(digest, None)
        if execution is not None:
            execution.terminate()

    def close(self):
        for digest in list(self.executions):
            self._discard(digest)
        shutil.rmtree(self.folder, ignore_errors=True)


# -- running a sweep's tasks -------------------------------------------------------------------------
def local_workers(workers, runs):
    """The sweep's :class:`WorkerPool` of ``workers`` processes (at most one per run), begun
    now, so that what the workers import is imported while the sweep builds; None if the
    runs go in this process (one worker, or no run)."""
    return started_pool(min(workers or os.cpu_count() or 1, runs), _start_runner)


def run_tasks(tasks, scenario, spec, workers=None, client=None, ssps=None, scratch=None, pool=None):
    """Rows as the runs finish, from this process (no ``pool``), the ``pool`` of
    :func:`local_workers` or a Dask cluster (``client``; ``ssps`` {use key: .ssp path}
    are sent to it as bytes); local workers keep their files in a folder in ``scratch``
    (None: the system's temporary folder)."""
    if not tasks:
        return
    if client is not None:
        yield from _run_on_dask(tasks, scenario, spec, client, ssps)
        return
    if pool is None:
        runner = Runner(scenario, spec, scratch)
        try:
            for task in tasks:
                yield runner.run(task, task["ssp"])
        finally:
            runner.close()
        return
    pool.ready(scenario, spec, scratch, {task["digest"]: task["ssp"] for task in tasks})
    with closing(pool.results(_pool_task, tasks)) as finished:
        for _, row in finished:
            yield row


_worker = threading.local()  # one Runner per worker thread (Dask workers may run several threads)


def _start_runner(scenario, spec, scratch, systems):
    """A worker's warm-up: its Runner, every system loaded and instantiated."""
    _worker.runner = Runner(scenario, spec, scratch)
    # every temporary file of this worker process (a run's rows) goes into its folder in the
    # sweep's temporary folder, which the sweep removes even when it had to kill the worker
    tempfile.tempdir = str(_worker.runner.folder)
    _worker.runner.warm(systems)


def _pool_task(task):
    return _worker.runner.run(task, task["ssp"])


@contextmanager
def dask_connection(client, name):
    """The dask.distributed Client to run on (or None): a scheduler address is connected
    to here, before anything is written, and closed at the end; the logs of a client
    opened here are kept quiet (:data:`QUIET_LOGS`), as a lost scheduler is said in one
    line (:class:`ClusterLost`)."""
    if not isinstance(client, str):
        yield client
        return
    try:
        from distributed import Client
    except ImportError:
        raise SweepError(f"{name}: a Dask cluster needs dask.distributed: pip install \"uuv-cosim[dask]\"") from None
    logs = [logging.getLogger(logger) for logger in QUIET_LOGS]
    levels = [log.level for log in logs]
    try:
        opened = Client(client, timeout=DASK_TIMEOUT)
    except (OSError, ValueError, TypeError) as error:
        raise SweepError(f"{name} {client}: cannot reach the scheduler ({error})") from None
    for log in logs:
        log.setLevel(logging.CRITICAL)
    try:
        yield opened
    finally:
        opened.close()
        for log, level in zip(logs, levels):
            log.setLevel(level)


class ClusterLost(Exception):
    """The Dask scheduler went away mid-sweep (the message names its address)."""


def _run_on_dask(tasks, scenario, spec, client, ssps):
    """Rows as the runs finish on the cluster. A lost worker's runs are retried on the
    others by the scheduler; a run that took several workers down with it is a failed
    row; a lost scheduler is :class:`ClusterLost`."""
    from distributed import as_completed
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker
    address = getattr(client.scheduler, "address", None) or "(unknown address)"
    try:
        # the .ssp travels as bytes: the workers need not share a file system with us
        data = {key: client.scatter(Path(path).read_bytes(), broadcast=True) for key, path in ssps.items()}
        futures = {client.submit(_dask_task, task, scenario, spec, data[task["run"].use], pure=False): task
                   for task in tasks}
    except OSError as error:
        raise ClusterLost(f"the Dask scheduler {address}: lost before the runs started ({error})") from None
    try:
        for future in as_completed(futures):
            try:
                yield future.result()
            except KilledWorker as killed:
                yield {"run_id": futures[future]["run"].run_id, "status": "failed",
                       "error": f"the run ended every Dask worker it was given ({killed})"}
    except (FutureCancelledError, OSError) as error:
        reason = " ".join(str(error).split()[:12])  # its first words, on one line
        raise ClusterLost(f"the Dask scheduler {address}: lost ({type(error).__name__}: {reason})") from None
    finally:
        try:
            client.cancel(list(futures))
        except (OSError, RuntimeError):
            pass  # nothing to cancel on a scheduler that is gone


def _dask_task(task, scenario, spec, ssp_bytes):
    """One run on a Dask worker, by that worker thread's Runner of this sweep (keyed by the spec's text)."""
    if not hasattr(_worker, "runners"):
        _worker.runners = {}
    runner = _worker.runners.get(task["sweep"])
    if runner is None:
        runner = _worker.runners[task["sweep"]] = Runner(scenario, spec)
    return runner.run(task, ssp_bytes)
