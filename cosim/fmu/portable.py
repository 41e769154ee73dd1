"""FMUs that run in hosts without Python of their own (C and C++ tools).

pythonfmu's Linux binary leaves every Python symbol undefined, so it loads only
into a process that already has a libpython (pythonfmu issues #192, #202, #206);
pythonfmu3's does the same. :func:`make_portable` puts the loader of
``pythonfmu_loader.c`` in its place (pythonfmu's binary moves to
``binaries/linux64/libpythonfmu-export.so``, pythonfmu3's to
``binaries/x86_64-linux/libpythonfmu-export.so``; the loader is compiled once
per FMI version from the same file, with ``-DUUV_COSIM_FMI3`` for 3.0) and
records, in ``resources/uuv_cosim_python.cfg``, the Python that built the FMU:
its libpython and its home. The blocks need only the standard library, and
pythonfmu's builder bundles its own Python side in ``resources/`` (which
pythonfmu puts on ``sys.path``), so no pythonpath is recorded unless an FMU
lacks that package (:func:`pythonfmu_path`). The loader uses the host's
interpreter when there is one and starts the recorded one otherwise; see the
loader's header and the README ("Using the FMUs in other tools") for the
environment variables that point an FMU at another Python.

The Windows binaries pythonfmu and pythonfmu3 ship are kept unchanged.
"""
import functools
import hashlib
import importlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import warnings
from pathlib import Path

from ..errors import PortabilityWarning
from .runtime import bundled_config, probe_modules, runtime_files

LOADER_SOURCE = Path(__file__).with_name("pythonfmu_loader.c")
LOADER_HEADERS = (Path(__file__).with_name("loader_python.h"),  # included by the loader's source
                  Path(__file__).with_name("loader_fast.h"))
# the start of the CPython an FMU carries: compiled against this interpreter's headers
BUNDLED_SOURCE = Path(__file__).with_name("loader_bundled.c")
PYTHON_CHOICES = ("bundled", "system")  # --python: the FMU carries its CPython, or uses the machine's
CONFIG_ENTRY = "resources/uuv_cosim_python.cfg"
REAL_BINARY = "libpythonfmu-export.so"
PLATFORMS = {2: "linux64", 3: "x86_64-linux"}  # the Linux binaries' folder in FMI 2.0 and 3.0
PLATFORM = PLATFORMS[2]
ENVIRONMENT = ("UUV_COSIM_LIBPYTHON", "UUV_COSIM_PYTHONHOME", "UUV_COSIM_PYTHONPATH")
COMPILE_FLAGS = ["-shared", "-fPIC", "-O2", "-s", "-fvisibility=hidden"]

_compiled = {}  # (compiler, source digest, FMI version) -> loader bytes, so one build compiles once


@functools.lru_cache(maxsize=1)
def shared_libpython():
    """Path of this interpreter's shared libpython, or None (a static-only build)."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    names = [sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY"),
             f"libpython{sysconfig.get_python_version()}{sys.abiflags}.so.1.0",
             f"libpython{sysconfig.get_python_version()}{sys.abiflags}.so"]
    folders = [libdir, os.path.join(libdir, sysconfig.get_config_var("MULTIARCH") or "")]
    for folder in folders:
        for name in names:
            if name and ".so" in name:
                candidate = os.path.join(folder, name)
                if os.path.isfile(candidate):
                    return os.path.realpath(candidate)
    return None


PYTHONFMU_PACKAGES = {2: "pythonfmu", 3: "pythonfmu3"}  # the Python side each exporter's binary imports


def pythonfmu_path(entries, fmi):
    """The folder to put on the FMU's pythonpath: None when the FMU bundles pythonfmu's
    Python side (``resources/pythonfmu/``, the builder's default), else the folder that
    holds this interpreter's copy, the only package beyond the standard library the
    FMU imports."""
    package = PYTHONFMU_PACKAGES[fmi]
    if f"resources/{package}/__init__.py" in entries:
        return None
    module = importlib.import_module(package)
    return os.path.dirname(os.path.dirname(os.path.abspath(module.__file__)))


@functools.lru_cache(maxsize=4)
def runtime_config(pythonpath=None):
    """The text of ``resources/uuv_cosim_python.cfg`` for the running interpreter; a
    ``pythonpath`` line only when one is given."""
    lines = [
        "# The Python that the uuv-cosim loader (the FMU's Linux binary) starts in a host without Python",
        "# of its own (a host with Python runs the FMU on its own interpreter): any CPython 3 with its",
        "# standard library (no numpy, no other package). Written by `uuv-cosim build` from the Python",
        "# that built this FMU. Overridden by the environment: UUV_COSIM_LIBPYTHON (another Python:",
        "# drops the lines below), UUV_COSIM_PYTHONHOME (its sys.base_prefix), UUV_COSIM_PYTHONPATH.",
        f"python = {sys.version.split()[0]} {sys.executable}",
        f"libpython = {shared_libpython() or ''}",
        f"home = {sys.base_prefix}",
    ]
    if pythonpath:
        lines.append(f"pythonpath = {pythonpath}")
    return "\n".join([*lines, ""])


def python_headers():
    """The folder of this interpreter's Python.h, or None (no development headers)."""
    folder = Path(sysconfig.get_paths()["include"])
    return folder if (folder / "Python.h").is_file() else None


def bundled_runtime_problem():
    """Why this interpreter cannot be carried in an FMU, or None."""
    if sys.platform != "linux":
        return f"the FMUs carry a Python only on Linux (this is {sys.platform})"
    if shared_libpython() is None:
        return f"this Python ({sys.executable}) has no shared libpython"
    if python_headers() is None:
        return f"this Python ({sys.executable}) has no development headers (Python.h)"
    return None


def fmi3_headers():
    """The folder of the FMI 3.0 standard headers (fmi3Functions.h, ...) pythonfmu3 ships:
    the FMI 3.0 loader is compiled against them, so every forwarded signature is checked."""
    import pythonfmu3

    return Path(pythonfmu3.__file__).parent / "pythonfmu-export" / "src" / "fmi"


def c_compiler():
    """The path of the system's C compiler (``$CC``, else ``cc``), or None."""
    return shutil.which(os.environ.get("CC", "cc"))


def compile_loader(fmi=2):
    """The loader's shared library for FMI version ``fmi`` as bytes, compiled with the
    system's C compiler (``$CC``, else ``cc``); None, with a :class:`PortabilityWarning`,
    when there is no compiler or it fails."""
    compiler = c_compiler()
    if sys.platform != "linux":
        return None
    if compiler is None:
        warnings.warn("no C compiler (cc, or $CC) found: the FMUs are built without the uuv-cosim loader, "
                      "so a host without Python must preload libpython (LD_PRELOAD); see the README",
                      PortabilityWarning, stacklevel=3)
        return None
    source = b"".join(path.read_bytes() for path in (LOADER_SOURCE, *LOADER_HEADERS, BUNDLED_SOURCE))
    headers = python_headers()
    key = (compiler, hashlib.sha256(source).hexdigest(), fmi, str(headers))
    if key not in _compiled:
        with tempfile.TemporaryDirectory(prefix="uuv_cosim_loader_") as tmp:
            target = Path(tmp) / "loader.so"
            # compiled from copies at fixed relative names: the bytes do not depend on the tree's location
            shutil.copyfile(LOADER_SOURCE, Path(tmp) / "loader.c")
            for header in LOADER_HEADERS:
                shutil.copyfile(header, Path(tmp) / header.name)
            version_flags = []
            if fmi == 3:
                shutil.copytree(fmi3_headers(), Path(tmp) / "fmi3")
                version_flags = ["-DUUV_COSIM_FMI3", "-Ifmi3"]
            bundled = []
            if headers is not None:  # else the loader starts only a Python on the machine
                shutil.copyfile(BUNDLED_SOURCE, Path(tmp) / "bundled.c")
                shutil.copytree(headers, Path(tmp) / "python")
                bundled = ["-Ipython", "bundled.c"]
            else:
                version_flags.append("-DUUV_COSIM_NO_BUNDLED_PYTHON")
            command = [compiler, *COMPILE_FLAGS, *version_flags, "-o", str(target), "loader.c", *bundled,
                       "-ldl", "-lpthread"]
            done = subprocess.run(command, cwd=tmp, capture_output=True, text=True)
            if done.returncode != 0:
                warnings.warn(f"compiling the uuv-cosim loader failed ({' '.join(command)}):\n{done.stderr}"
                              "the FMUs are built without it; a host without Python must preload libpython",
                              PortabilityWarning, stacklevel=3)
                return None
            _compiled[key] = target.read_bytes()
    return _compiled[key]


def make_portable(entries, identifier, loader, fmi=2, python="bundled"):
    """Rewrite an FMU's ``{name: bytes}`` entries in place so its Linux binary is
    the loader; ``loader`` from :func:`compile_loader` of the same FMI version
    (None: leave as built). ``python``: "bundled", the FMU carries this interpreter
    (:mod:`cosim.fmu.runtime`); "system", it records this interpreter's files and
    uses them, or another Python on the machine, where it runs."""
    platform = PLATFORMS[fmi]
    binary = f"binaries/{platform}/{identifier}.so"
    if loader is None or binary not in entries:
        return entries
    config = None
    if python == "bundled":
        problem = bundled_runtime_problem()
        if problem is None:
            files = runtime_files(probe_modules(entries, fmi), shared_libpython())
            entries.update({f"resources/{name}": data for name, data in files.items()})
            config = bundled_config(files, shared_libpython())
        else:
            warnings.warn(f"{problem}: {identifier}.fmu carries no Python and uses one on the machine it runs on "
                          "(as with --python system)", PortabilityWarning, stacklevel=3)
    if config is None:
        if shared_libpython() is None:
            warnings.warn(f"this Python ({sys.executable}) has no shared libpython: {identifier}.fmu records none, "
                          "so a host without Python needs UUV_COSIM_LIBPYTHON set to a libpython3.x.so",
                          PortabilityWarning, stacklevel=3)
        config = runtime_config(pythonfmu_path(entries, fmi))
    entries[f"binaries/{platform}/{REAL_BINARY}"] = entries.pop(binary)
    entries[binary] = loader
    entries[CONFIG_ENTRY] = config.encode("utf-8")
    return entries
