"""A command's figures drawn by a process of their own, started when the command starts.

Importing matplotlib costs a process 0.6-0.9 s, about as much as drawing and
writing the PNG after it: `uuv-cosim run` and `uuv-cosim sweep` (:func:`drawn_aside`)
start a child that imports it while the runs simulate, on another core, and
:func:`cosim.runner.plots.start_plot` (a run's figure, while its data file is
written) or :func:`cosim.study.plots.plot_sweep` (a sweep's plots) hands it what
to draw (:func:`hand_over`). The child calls the
function the parent would have called, with the same arguments; should it be
gone, fail or hang, the parent calls it instead, so the PNG is the same either way.

The child ignores Ctrl-C and SIGTERM (its parent decides what a signal ends, and
may still write what a stopped run recorded) and ends when its input closes,
which happens also when the parent dies of a signal it cannot handle.
"""
import contextlib
import importlib
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

# s: how long a figure may take in the child before it is drawn here instead
DRAW_TIMEOUT = 120.0

_child = None  # the process of the command in progress (a CLI process runs one command)


@contextlib.contextmanager
def drawn_aside(prepare):
    """While in the block, the first :func:`hand_over` goes to a child started now, which calls
    ``prepare()`` (a module's function: it imports what drawing needs) while it waits; none
    on a machine with one core, where it would only add its start."""
    global _child
    if (os.cpu_count() or 1) < 2:
        yield
        return
    _child = _start(prepare)
    try:
        yield
    finally:
        child, _child = _child, None
        if child is not None:
            _end(child)


def hand_over(function, path, *args):
    """Have the child call ``function(path, *args)`` (a module's function, which writes the
    file ``path``), which it does while the caller goes on: a :class:`Handed`, or None if
    there is no child (then the caller calls ``function``)."""
    global _child
    child, _child = _child, None  # one figure per child
    if child is None:
        return None
    try:
        child.stdin.write(pickle.dumps((function, str(path), args), protocol=pickle.HIGHEST_PROTOCOL))
        child.stdin.close()
    except (OSError, pickle.PicklingError):  # a child that is gone: BrokenPipeError
        _end(child)
    return Handed(child, Path(path))


class Handed:
    """A call handed to the child: :meth:`done` waits for it, :meth:`cancel` ends it."""

    def __init__(self, child, path):
        self.child, self.path = child, path

    def done(self):
        """True if the child made the file; False (the child ended) if it did not, in time."""
        try:
            self.child.wait(timeout=DRAW_TIMEOUT)
        except subprocess.TimeoutExpired:
            _end(self.child)
            return False
        return self.child.returncode == 0 and self.path.is_file()

    def cancel(self):
        """End the child if it is still at work (its file may be half written: the caller's to remove)."""
        _end(self.child)


def _start(prepare):
    """The child, running ``prepare``; None if it cannot be started (also when this Python
    does not know its own interpreter, as an embedding host's may not)."""
    if not sys.executable:
        return None
    here = str(Path(__file__).resolve().parents[2])  # the folder cosim is imported from
    environment = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [here, os.environ.get("PYTHONPATH")])))
    try:
        return subprocess.Popen([sys.executable, "-m", __name__, prepare.__module__, prepare.__qualname__],
                                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                env=environment)
    except OSError:
        return None


def _end(child):
    if child.poll() is None:
        child.kill()
    child.wait()
    with contextlib.suppress(OSError):
        child.stdin.close()


def _serve(module, name):
    """The child: ``module.name()`` now, then the call that arrives (none: end)."""
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, signal.SIG_IGN)
    getattr(importlib.import_module(module), name)()
    payload = sys.stdin.buffer.read()
    if not payload:
        return 0
    function, path, args = pickle.loads(payload)
    function(path, *args)
    return 0


if __name__ == "__main__":
    sys.exit(_serve(*sys.argv[1:3]))
