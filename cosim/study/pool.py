"""Local worker processes: the project's one process pool.

The sweep's pool and the paper report's (:class:`WorkerPool`: its forkserver
started, and importing what the workers need, while the caller builds what they
load; the workers warm before their first item),
:func:`map_in_processes` (the sensitivity study) and anything else that wants
local worker processes go through :func:`_executor`, so the start method, the
signal rules and the clean-up are decided here only:

* workers start from the forkserver, a clean process (not a copy of one that
  may hold FMUs), and are given no main script to re-run: a user's script that
  calls ``cosim.sweep(...)`` at its top level is not run again in each worker
  (the function a worker runs must live in an importable module, not __main__);
* a worker dies with the process that started it whatever ended that one (on
  Linux: ``prctl(PR_SET_PDEATHSIG)``; the forkserver itself ends when the
  sweep's process does), so a killed sweep leaves no process behind;
* Ctrl-C, SIGTERM and SIGHUP are the parent's (it keeps what has finished):
  the workers ignore them, and the parent kills the workers of the runs that
  it gives up.
"""
import ctypes
import multiprocessing
import multiprocessing.connection
import multiprocessing.forkserver
import os
import pickle
import shutil
import signal
import sys
import tempfile
import threading
import types
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import closing, contextmanager
from multiprocessing.context import ForkServerContext, ForkServerProcess

from ..errors import STOP_SIGNALS

PR_SET_PDEATHSIG = 1      # linux/prctl.h
# what a worker that runs FMUs imports (fmpy brings numpy), with the module of the function it
# runs: imported once, by the forkserver as it starts, so that each worker it forks has them,
# rather than each importing them anew, all at once, on the cores the parent is building on
PRELOAD = ("fmpy.fmi2", "fmpy.model_description")

_main_swap = threading.Lock()


@contextmanager
def _no_main_script():
    """sys.modules["__main__"] as an empty module while a worker is launched: multiprocessing
    then sends the worker no main script to import (which would re-run a script's top level)."""
    with _main_swap:
        main = sys.modules["__main__"]
        sys.modules["__main__"] = types.ModuleType("__main__")
        try:
            yield
        finally:
            sys.modules["__main__"] = main


class _WorkerProcess(ForkServerProcess):
    @staticmethod
    def _Popen(process_obj):
        with _no_main_script():
            return ForkServerProcess._Popen(process_obj)


class _WorkerContext(ForkServerContext):
    """forkserver, without the main script."""
    Process = _WorkerProcess


def die_with_parent():
    """End this worker when the process that started it ends, whatever ended that one.

    A forkserver worker's parent in the kernel's sense is the forkserver, and the
    forkserver lives as long as any worker does (each holds its "alive" pipe), so
    neither dies of the other: a thread here waits on the starting process's
    sentinel (a pipe that process holds open) and ends the worker when it closes.
    PR_SET_PDEATHSIG (Linux) covers the forkserver's death too."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):
            pass
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_when_ended, args=(parent.sentinel,), daemon=True,
                         name="uuv-cosim parent watch").start()


def _exit_when_ended(sentinel):
    multiprocessing.connection.wait([sentinel])
    os._exit(1)


def _start_worker(initializer, initargs):
    for number in STOP_SIGNALS:
        signal.signal(number, signal.SIG_IGN)  # the parent's: it keeps what has finished
    die_with_parent()
    if initializer is not None:
        initializer(*initargs)


def _kill_workers(pool):
    """End the pool's workers now (their unfinished runs are given up): they ignore SIGTERM.
    Python 3.14 has ProcessPoolExecutor.kill_workers(); before it, the pool's processes
    are only in its _processes."""
    _quiet_manager_thread()
    if hasattr(pool, "kill_workers"):
        pool.kill_workers()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        if process.is_alive():
            process.kill()


def _quiet_manager_thread():
    """Once a pool's workers are killed, its manager thread (concurrent.futures'
    _ExecutorManagerThread) can fail on the queues its shutdown closes under it, and
    threading prints that as a traceback (seen on Python 3.11 after a SIGTERM stopped a
    sweep): the pool is given up by then, so this process drops what that thread raises."""
    previous = threading.excepthook
    if getattr(previous, "drops_manager_thread", False):
        return

    def hook(arguments):
        if type(arguments.thread).__name__ != "_ExecutorManagerThread":
            previous(arguments)
    hook.drops_manager_thread = True
    threading.excepthook = hook


def _executor(workers, initializer=None, initargs=(), runs=None):
    """A ProcessPoolExecutor of ``workers`` worker processes under this module's rules;
    ``runs``, the function the workers will run (its module is preloaded: :data:`PRELOAD`;
    only the first pool of a process starts the forkserver, and with it what it preloads)."""
    context = _WorkerContext()
    context.set_forkserver_preload([*PRELOAD, *([runs.__module__] if runs is not None else [])])
    return ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_start_worker,
                               initargs=(initializer, initargs))


def _finished(pool, function, items):
    """(index, function(items[index])) as each item finishes on ``pool``; closing the
    generator cancels what has not started and kills the workers of what runs."""
    futures = {pool.submit(function, item): i for i, item in enumerate(items)}
    pending = set(futures)
    try:
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                yield futures[future], future.result()
    finally:
        for future in pending:
            future.cancel()
        if pending:
            _kill_workers(pool)


def in_processes(function, items, workers, initializer=None, initargs=()):
    """(index, function(items[index])) as each item finishes, on ``workers`` local
    worker processes (each runs ``initializer(*initargs)`` once). The items start in
    the order given. Closing the generator (an error, Ctrl-C) cancels what has not
    started and kills the workers of what runs."""
    pool = _executor(workers, initializer, initargs, runs=function)
    clean = False
    try:
        yield from _finished(pool, function, items)
        clean = True
    finally:
        pool.shutdown(wait=clean, cancel_futures=True)


class WorkerPool:
    """``workers`` local worker processes that are warm before their first item. The
    forkserver they fork from starts at once, and imports what they need (:data:`PRELOAD`)
    while the caller builds what they will load; :meth:`ready` forks them, and each runs
    ``warm_up(*setup)`` once (loading the systems it will run) before its first item.
    :meth:`results` runs items on them (as many calls as wanted: a report's runs and its
    sensitivity cases share the workers); :meth:`close` ends them (at once, unfinished
    items given up, unless everything finished). A worker's temporary files
    (``tempfile``'s folder) are in the pool's own folder, which :meth:`close` removes,
    also after a worker was killed."""

    def __init__(self, workers, warm_up):
        self.workers = workers
        self._folder = tempfile.mkdtemp(prefix="uuv_cosim_pool_")
        self._setup_path = os.path.join(self._folder, "setup.pickle")
        self._pool = _executor(workers, _warm_up_once, (self._setup_path, warm_up, self._folder), runs=warm_up)
        self._forked = False
        self._clean = True
        multiprocessing.forkserver.ensure_running()  # it preloads while the caller builds: no waiting here

    def ready(self, *setup):
        """Hand ``setup`` (picklable) to every worker's ``warm_up``, and fork the workers."""
        with open(self._setup_path + ".part", "wb") as file:
            pickle.dump(setup, file)
        os.replace(self._setup_path + ".part", self._setup_path)
        self._forked = True
        for _ in range(self.workers):  # the executor starts a process per waiting item: all of them now
            self._pool.submit(_started)

    def results(self, function, items):
        """(index, function(items[index])) as each item finishes; closing the generator
        early gives up the unfinished items and kills the workers."""
        self._clean = False
        yield from _finished(self._pool, function, items)
        self._clean = True

    def close(self):
        if not self._clean:
            _kill_workers(self._pool)  # running an item given up
        self._pool.shutdown(wait=self._clean and self._forked, cancel_futures=True)
        shutil.rmtree(self._folder, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exception):
        self.close()


@contextmanager
def started_pool(workers, warm_up):
    """A :class:`WorkerPool` of ``workers`` processes (its forkserver started now), as a
    context; None (the caller runs its items in its own process) for one worker."""
    if workers <= 1:
        yield None
        return
    with WorkerPool(workers, warm_up) as pool:
        yield pool


def _started():
    """The item each worker is started by (it returns once the worker is warm)."""


def _warm_up_once(setup_path, warm_up, folder):
    tempfile.tempdir = tempfile.mkdtemp(prefix="worker_", dir=folder)
    with open(setup_path, "rb") as file:
        warm_up(*pickle.load(file))


def map_in_processes(function, items, workers=None, costs=None, progress=None, pool=None):
    """``[function(item) for item in items]`` on local worker processes (``pool``, a
    :class:`WorkerPool` made ready, else new ones: :func:`in_processes`); in this
    process when workers is 1 and no pool is given.

    costs     an estimate of each item's cost (any unit), or None: the items start
              costliest first, so that the last to finish is a short one
    progress  callable(done, total) after each item, or None
    """
    items = list(items)
    workers = min(workers or os.cpu_count() or 1, len(items) or 1)
    order = sorted(range(len(items)), key=lambda i: -costs[i]) if costs else list(range(len(items)))
    ordered = [items[i] for i in order]
    if pool is not None:
        finished = pool.results(function, ordered)
    elif workers == 1:
        finished = ((k, function(item)) for k, item in enumerate(ordered))
    else:
        finished = in_processes(function, ordered, workers)
    results = [None] * len(items)
    with closing(finished):
        for done, (k, result) in enumerate(finished, 1):
            results[order[k]] = result
            if progress:
                progress(done, len(items))
    return results
