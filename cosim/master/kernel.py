"""The step kernel: a communication step's FMI calls made from C, in one call from Python.

Each FMI call of a step costs the master a ctypes call with Python frames around it
(1-2 us, 17 calls a step in the default system): more than some FMUs take to answer.
``step_kernel.c`` makes the calls of a whole step (the algorithm's plan: set inputs
from the slots, step, read outputs into the slots) in one call, and hands every call
it cannot judge back to :class:`cosim.master.exchange.Exchange` (a status above
warning, a log entry, an output that is not finite), which judges it as it judges the
calls it makes itself. The results are the same to the bit.

The kernel is compiled with the system's C compiler (``$CC``, else ``cc``) on first use
into the user's cache folder (:func:`cosim.files.cache_folder`, ``kernel/``),
named by the SHA-256 of its source, the compiler and the machine's kind, written aside
and renamed; where there is no compiler, the compile fails, or ``UUV_COSIM_STEP_KERNEL=0``,
the master makes the calls from Python.
"""
import ctypes
import functools
import hashlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from ..files import cache_folder
from ..fmu.portable import c_compiler

SOURCE = Path(__file__).with_name("step_kernel.c")
SWITCH = "UUV_COSIM_STEP_KERNEL"  # "0": the master makes every FMI call from Python
COMPILE_FLAGS = ["-shared", "-fPIC", "-O2"]

# step_kernel.c's call kinds (FMI 2.0's; FMI 3.0's are FMI3 more), and its statuses for an
# output that is not finite and for an fmi3DoStep that asked to end the simulation
SET_INPUTS, DO_STEP, GET_OUTPUTS, FMI3 = 0, 1, 2, 3
NOT_FINITE, TERMINATED = -2, -3


class Call(ctypes.Structure):
    """step_kernel.c's Call."""
    _fields_ = [("kind", ctypes.c_int), ("function", ctypes.c_void_p), ("instance", ctypes.c_void_p),
                ("vrs", ctypes.c_void_p), ("n", ctypes.c_size_t), ("values", ctypes.c_void_p),
                ("sources", ctypes.c_void_p), ("log_count", ctypes.POINTER(ctypes.c_long)),
                ("last_time", ctypes.c_double)]


def enabled():
    return os.environ.get(SWITCH, "1") != "0"


@functools.lru_cache(maxsize=1)
def step_function():
    """The kernel's ``cosim_step`` (ctypes), or None where it cannot be had."""
    compiler = c_compiler()
    if compiler is None or sys.platform == "win32":
        return None
    try:
        source = SOURCE.read_bytes()
    except OSError:  # an installation without it
        return None
    # a cache folder may be shared by machines of other kinds (a home on a network)
    key = hashlib.sha256(source + f"{compiler}\0{sys.platform}\0{os.uname().machine}".encode()).hexdigest()[:16]
    library = _cached(key, source, compiler) or _compiled_aside(source, compiler)
    if library is None:
        return None
    function = library.cosim_step
    function.argtypes = [ctypes.POINTER(Call), ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_double,
                         ctypes.c_double, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_long)]
    function.restype = ctypes.c_int
    function.library = library  # kept loaded as long as the function is
    return function


def _cached(key, source, compiler):
    """The kernel from the cache folder, compiled there first if it is not yet; None if the
    folder cannot be written."""
    folder = cache_folder() / "kernel"
    target = folder / f"step_kernel_{key}.so"
    try:
        if not target.is_file():
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(prefix=".step_kernel_", dir=folder) as tmp:
                built = _compile(source, compiler, Path(tmp))
                if built is None:
                    return None
                os.replace(built, target)  # whole or not at all, also with a second process at it
        return ctypes.CDLL(str(target))
    except OSError:
        return None


def _compiled_aside(source, compiler):
    """The kernel compiled in a temporary folder (removed once loaded), or None."""
    try:
        with tempfile.TemporaryDirectory(prefix="uuv_cosim_step_kernel_") as tmp:
            built = _compile(source, compiler, Path(tmp))
            return None if built is None else ctypes.CDLL(str(built))
    except OSError:
        return None


def _compile(source, compiler, folder):
    (folder / "step_kernel.c").write_bytes(source)
    target = folder / "step_kernel.so"
    done = subprocess.run([compiler, *COMPILE_FLAGS, "-o", str(target), "step_kernel.c"], cwd=folder,
                          capture_output=True)
    return target if done.returncode == 0 and target.is_file() else None
