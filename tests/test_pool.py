"""The warm worker pool (cosim.study.pool.WorkerPool): its forkserver starts at once, before the
caller has anything for the workers, and they fork from it when the pool is ready; each runs
its warm-up once before its first item, and closing the pool ends every worker and removes its
temporary files."""
import os
import tempfile
import time
from pathlib import Path

import psutil

from cosim.study.pool import WorkerPool


def _warm_up(folder):
    """A worker's warm-up: a file named after the worker, written once."""
    marker = Path(folder) / f"{os.getpid()}.warm"
    assert not marker.exists(), "warm-up ran twice in one worker"
    marker.write_text(str(time.monotonic()))


def _item(folder):
    """What an item sees: its worker, whether the warm-up ran before it, where its temporary files go."""
    return os.getpid(), (Path(folder) / f"{os.getpid()}.warm").exists(), tempfile.gettempdir()


def _workers_of(pool, count, timeout=20.0):
    """The pool's worker processes once ``count`` are alive (children of this process or of its forkserver)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = [p for p in psutil.Process().children(recursive=True) if p.pid in (pool._pool._processes or {})]
        if len(found) >= count:
            return found
        time.sleep(0.05)
    raise AssertionError(f"fewer than {count} workers after {timeout} s")


def _forkserver_is_running():
    from multiprocessing import forkserver
    pid = getattr(forkserver._forkserver, "_forkserver_pid", None)
    return pid is not None and psutil.pid_exists(pid)


def test_the_forkserver_starts_at_once_and_the_workers_are_warm_before_their_first_item(tmp_path):
    with WorkerPool(2, _warm_up) as pool:
        assert _forkserver_is_running()         # importing what the workers need, before ready()
        assert not list(tmp_path.iterdir())     # no worker, no warm-up without the setup
        pool.ready(str(tmp_path))
        started = _workers_of(pool, 2)
        seen = [result for _, result in pool.results(_item, [str(tmp_path)] * 8)]
        again = [result for _, result in pool.results(_item, [str(tmp_path)] * 2)]  # a second batch, same workers
        folder = Path(pool._folder)
    pids = {pid for pid, _, _ in seen + again}
    assert pids <= {p.pid for p in started}
    assert all(warm for _, warm, _ in seen + again)
    # every worker warmed up once (as it started, whether or not an item came its way)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{p.pid}.warm" for p in started)
    assert all(Path(temporary).parent == folder for _, _, temporary in seen)  # in the pool's own folder
    assert not folder.exists()
    assert not any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE for p in started)


def test_closing_a_pool_that_was_never_ready_leaves_no_worker_and_no_folder():
    pool = WorkerPool(2, _warm_up)
    folder = Path(pool._folder)
    pool.close()
    assert not pool._pool._processes and not folder.exists()


def test_closing_a_pool_while_its_workers_warm_up_ends_them(tmp_path):
    pool = WorkerPool(2, _slow_warm_up)
    pool.ready(str(tmp_path))
    started = _workers_of(pool, 2)
    folder = Path(pool._folder)
    pool.close()
    gone, alive = psutil.wait_procs(started, timeout=10)
    assert not alive and not folder.exists()


def _slow_warm_up(folder):
    time.sleep(1.0)


def test_a_killed_pools_manager_thread_fails_quietly_and_other_threads_do_not(monkeypatch):
    import threading

    from cosim.study import pool as pool_module
    seen = []
    monkeypatch.setattr(threading, "excepthook", lambda arguments: seen.append(type(arguments.exc_value)))
    pool_module._quiet_manager_thread()

    class _ExecutorManagerThread(threading.Thread):  # concurrent.futures' name for it
        def run(self):
            raise OSError("handle is closed")

    for thread in (_ExecutorManagerThread(), threading.Thread(target=lambda: 1 / 0)):
        thread.start()
        thread.join()
    assert seen == [ZeroDivisionError]
