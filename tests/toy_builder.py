"""Test helper: the toy FMUs of tests/toys/, built with pythonfmu.

Every pythonfmu FMU in a process shares one interpreter and one ``sys.modules``, so each toy has a
module and class name of its own (``uuvtest_*`` / ``UuvTest*``), defined directly as
``class Name(Fmi2Slave):`` with its methods in the class body (pythonfmu 0.7.0's loader needs both;
see cosim/fmu/build.py ENTRY_TEMPLATE)."""
import shutil
import sys
import tempfile
from pathlib import Path

from pythonfmu.builder import FmuBuilder

TOYS = Path(__file__).resolve().parent / "toys"


def build_toy(module, dest):
    """Build tests/toys/<module>.py into an FMU in the folder ``dest``; returns the FMU's path."""
    with tempfile.TemporaryDirectory(prefix="uuvtest_sources_") as sources:
        script = Path(sources) / f"{module}.py"
        shutil.copy(TOYS / script.name, script)  # built from a copy: no __pycache__ in the source tree
        try:
            return Path(FmuBuilder.build_FMU(script, dest=dest))
        finally:  # the builder imported the script; forget it so the FMUs load their own copy
            sys.modules.pop(module, None)
            while sources in sys.path:
                sys.path.remove(sources)
