"""``uuv-cosim build``: the block FMUs from the model package :mod:`fmus`.

Each FMU bundles the files of :mod:`fmus` its variant runs (:mod:`cosim.fmu.sources`)
under a package name of its own (``FmuRecipe.package_for``: ``uuv_cosim_<block>`` for a
block's default variant, ``uuv_cosim_<block>_<variant>`` for another), because every
pythonfmu FMU in one process shares one interpreter and one ``sys.modules`` (pythonfmu
issue #228): two FMUs that both bundled a module called ``model`` or ``common`` would
get each other's code. The blocks import their siblings relatively, so the same files
work in the source tree and inside the FMU.

Each block variant is one slave description (``fmus/<block>/slave*.py``, on
:class:`fmus.common.slave.BlockSlave`) and two exporters: pythonfmu writes it
as an FMI 2.0 FMU, pythonfmu3 as an FMI 3.0 FMU (``fmi=3``), the entry point
mixing the exporter's class (``fmus/common/fmi<N>_export.py``) into the block's.
An FMI 3.0 FMU's package ends in ``_fmi3``, so that FMI 2.0 and 3.0 FMUs of
the same block can share a process.

Builds are reproducible: the model description carries a GUID (FMI 3.0: an
instantiation token) derived from the interface and a fixed generation date,
and the archive is rewritten with sorted entries and fixed timestamps, so the
same sources give the same bytes.
"""
import importlib.metadata
import importlib.util
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from ..catalog import DEFAULT_VARIANTS, VARIANTS, fmi_version
from ..files import replace_file
from .archive import write_archive
from .portable import PYTHON_CHOICES, compile_loader, make_portable
from .runtime import RUNTIME_FOLDER
from .sources import SOURCE_ROOT, bundled_files

ENTRY_TEMPLATE = '''"""FMU entry point written by `uuv-cosim build`; the model is in package {package}."""
import importlib

from pythonfmu import Fmi2Slave  # noqa: F401  (pythonfmu's loader looks for its subclasses here)


# The bases are imported inline: pythonfmu's loader scans this module's namespace
# for Fmi2Slave subclasses, so this class must be the only one in it.
class {identifier}(importlib.import_module("{package}.{block}.{slave_module}").{slave_class_name},
                   importlib.import_module("{package}.common.fmi2_export").Fmi2Export):
    """{description}"""

    # pythonfmu 0.7.0's loader evaluates code in this module's namespace after
    # dropping its reference to the module; a function defined here holds the
    # namespace alive, else a second instance in the process crashes.
    def entry_namespace(self):
        return globals()
'''

ENTRY_TEMPLATE_FMI3 = '''"""FMU entry point written by `uuv-cosim build --fmi 3`; the model is in package {package}."""
import importlib

from pythonfmu3 import Fmi3Slave

Block = importlib.import_module("{package}.{block}.{slave_module}").{slave_class_name}
Export = importlib.import_module("{package}.common.fmi3_export").Fmi3Export


# pythonfmu3 finds the slave class by a regular expression over this file's text:
# the bases stand on the class line, without parentheses, Fmi3Slave among them
# (and no other text here may look like such a line).
class {identifier}(Block, Export, Fmi3Slave):
    """{description}"""
'''
ENTRY_TEMPLATES = {2: ENTRY_TEMPLATE, 3: ENTRY_TEMPLATE_FMI3}
FAST_PATH_ENTRY = "resources/uuv_cosim_fast_path.txt"  # read by cosim/fmu/loader_fast.h


def _stage(recipe, staging, fmi):
    """Lay out the FMU's Python sources under ``staging``; returns the entry script."""
    package = recipe.package_for(fmi)
    package_dir = staging / package
    for file in bundled_files(recipe, fmi):
        (package_dir / file).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(SOURCE_ROOT / file, package_dir / file)
    slave = recipe.slave_class()
    entry = staging / f"{package}_entry.py"
    entry.write_text(ENTRY_TEMPLATES[fmi].format(
        package=package, block=recipe.block, slave_module=recipe.slave_module, slave_class_name=slave.__name__,
        identifier=recipe.identifier, description=slave.description), encoding="utf-8")
    return entry, package_dir


def _finish(path, recipe, loader, fmi, python):
    """Swap in the portable loader and rewrite the archive reproducibly."""
    with zipfile.ZipFile(path) as archive:
        entries = {info.filename: archive.read(info) for info in archive.infolist()}
    if fmi == 3:
        # pythonfmu3 adds its C++ wrapper as sources/; FMI 3.0 reserves that folder for sources
        # the FMU can be compiled from (with a buildDescription.xml), which these are not
        entries = {name: data for name, data in entries.items() if not name.startswith("sources/")}
    else:  # the module whose take_made_instance() gives the loader the slave it calls directly
        entries[FAST_PATH_ENTRY] = f"{recipe.package_for(fmi)}.common.fmi2_export\n".encode()
    entries.update(compiled_sources(entries))
    write_archive(path, make_portable(entries, recipe.identifier, loader, fmi, python))


# compiles {name: source bytes} from stdin into {pyc name: bytes} on stdout, as pickles
COMPILER_SCRIPT = """
import importlib._bootstrap_external as external, importlib.util, pickle, sys
sys.pycache_prefix = None  # the caller's PYTHONPYCACHEPREFIX would name the pycs outside the FMU
sources = pickle.load(sys.stdin.buffer)
compiled = {importlib.util.cache_from_source(name, optimization=""): bytes(external._code_to_hash_pyc(
    compile(sources[name], name, "exec", dont_inherit=True, optimize=0), importlib.util.source_hash(sources[name]),
    True)) for name in sorted(sources)}
pickle.dump(compiled, sys.stdout.buffer)
"""


def compiled_sources(entries):
    """{``resources/.../__pycache__/<name>.<tag>.pyc``: bytes} of every Python source the FMU
    imports from its resources (the blocks, pythonfmu's Python side, the entry script), so
    that a host running this Python version imports them without compiling them (a tenth
    of a second for the six FMUs, in every process and worker); another version ignores
    them and compiles as before. Each is checked against its source's hash when imported
    (PEP 552: an edited source is compiled afresh). Compiled by a fresh interpreter with a
    fixed hash seed: the same sources give the same bytes (no time stamps, sets in a fixed
    order, references as a fresh process makes them); none if that interpreter fails."""
    sources = {name: data for name, data in entries.items()
               if name.startswith("resources/") and name.endswith(".py")
               and not name.startswith(f"resources/{RUNTIME_FOLDER}/")}
    if not sources:
        return {}
    done = subprocess.run([sys.executable, "-S", "-c", COMPILER_SCRIPT], input=pickle.dumps(sources),
                          capture_output=True, env=dict(os.environ, PYTHONHASHSEED="0"))
    return pickle.loads(done.stdout) if done.returncode == 0 else {}


def check_python(python):
    if python not in PYTHON_CHOICES:
        raise ValueError(f"python={python!r}: expected one of {', '.join(PYTHON_CHOICES)} (the FMU carries "
                         "its own CPython, or uses the one on the machine it runs on)")
    return python


def installed_builder(exporter):
    """The ``FmuBuilder`` of the installed ``exporter`` package (pythonfmu or pythonfmu3).

    Every FMU the exporter writes bundles the exporter's own Python files in its resources,
    which its binary puts first on ``sys.path``: in a process that instantiates such an FMU
    before its first build (a run of a built .ssp, fmpy.simulate_fmu of Gen2Uuv.fmu), the
    exporter is imported from that unpacked copy and stays in ``sys.modules`` after the host
    removes the folder. A builder from there finds no binaries beside it and writes FMUs
    without any, so a copy from anywhere but the installed package is set aside first."""
    installed = Path(importlib.metadata.distribution(exporter).locate_file(exporter)).resolve()
    cached = sys.modules.get(exporter)
    if cached is not None and Path(cached.__file__).resolve().parent != installed:
        for name in [m for m in sys.modules if m == exporter or m.startswith(exporter + ".")]:
            del sys.modules[name]
    if exporter not in sys.modules:
        # by its file, not by sys.path, whose first folders may be live FMUs' resources with copies
        spec = importlib.util.spec_from_file_location(exporter, installed / "__init__.py",
                                                      submodule_search_locations=[str(installed)])
        module = importlib.util.module_from_spec(spec)
        sys.modules[exporter] = module
        spec.loader.exec_module(module)
    return importlib.import_module(f"{exporter}.builder").FmuBuilder


def build_fmu(recipe, out_dir, fmi=2, python=PYTHON_CHOICES[0]):
    """Build one FMU of FMI version ``fmi`` (2 or 3) into ``out_dir``; returns its path
    (``<identifier>.fmu``). Its Linux binary is the portable loader (:mod:`cosim.fmu.portable`,
    compiled once per process and FMI version) where a C compiler exists; ``python``:
    "bundled", the FMU carries this CPython (:mod:`cosim.fmu.runtime`), or "system"."""
    fmi = fmi_version(fmi)
    check_python(python)
    FmuBuilder = installed_builder("pythonfmu3" if fmi == 3 else "pythonfmu")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    destination = out_dir / f"{recipe.identifier}.fmu"
    package = recipe.package_for(fmi)
    # built and finished aside, then renamed into place: a concurrent build into the same
    # folder, or a failure, never leaves a half-written FMU under its name
    with tempfile.TemporaryDirectory(prefix="uuv_cosim_build_") as tmp:
        staging, aside = Path(tmp) / "sources", Path(tmp) / "fmu"
        staging.mkdir()
        aside.mkdir()
        built = aside / destination.name
        entry, package_dir = _stage(recipe, staging, fmi)
        # an instance of this FMU in this process leaves its modules cached: build from the staged copy
        for name in [m for m in sys.modules if m.partition(".")[0] in (package, entry.stem)]:
            del sys.modules[name]
        try:
            # pythonfmu takes the FMU's file name, pythonfmu3 its folder (and names it by the identifier)
            FmuBuilder.build_FMU(entry, dest=aside if fmi == 3 else built, project_files=[package_dir])
        finally:
            # the builder imported the staged copy; forget it so the next build starts clean
            for name in [m for m in sys.modules if m == package or m.startswith(package + ".")
                         or m == entry.stem]:
                del sys.modules[name]
            while str(staging) in sys.path:
                sys.path.remove(str(staging))
        _finish(built, recipe, compile_loader(fmi), fmi, python)
        replace_file(built, destination)
    return destination


def build_fmus(out_dir, recipes=None, fmi=2, python=PYTHON_CHOICES[0]):
    """Build every recipe's FMU into ``out_dir`` (default: each block's default
    variant, see :mod:`cosim.catalog`); returns {block: path}. ``fmi``: the FMI
    version of every FMU (2 or 3), or {block: version} (blocks not named: 2);
    ``python``: as for :func:`build_fmu`."""
    check_python(python)
    if recipes is None:
        recipes = [VARIANTS[block][name] for block, name in DEFAULT_VARIANTS.items()]
    versions = fmi if isinstance(fmi, dict) else {recipe.block: fmi for recipe in recipes}
    return {recipe.block: build_fmu(recipe, out_dir, versions.get(recipe.block, 2), python) for recipe in recipes}
