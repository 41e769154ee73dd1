"""The build cache: the FMUs and the .ssp of one choice of variants and FMI versions, built
once and kept in the user's cache folder, so that a run with nothing changed reuses them.

An entry is named by its key, the SHA-256 of everything that goes into the build
(:func:`build_inputs`): each block's variant (or a user's FMU, by its bytes), its FMI
version and the bytes of the files its FMU bundles; the builder's own code (every file of
:mod:`cosim.fmu`, the loader's C sources among them, and the modules that package the
.ssp); the parameter sets; the Python the FMUs are built by and record (its version,
executable, and its libpython's size and time stamp); the versions of the packages whose
code lands in the FMUs; the C compiler the loader is compiled with. A changed source gives
another key, so it is built afresh.

The folder: ``$UUV_COSIM_CACHE``, else ``$XDG_CACHE_HOME/uuv-cosim``, else
``~/.cache/uuv-cosim``; its ``builds/<key>/`` holds ``gen2_uuv.ssp``, ``fmus/*.fmu`` and
``entry.json`` (every file's SHA-256, and the inputs the key was computed from).

Concurrent runs: an entry is built in a hidden folder beside it and renamed into place
whole (one rename of a folder, atomic on POSIX); when two runs build the same entry at
once, the first rename wins and the other run uses its own build. A reader checks every
file it takes against ``entry.json`` and takes the bytes it checked (copied into the
run's own folder), so an entry replaced or removed meanwhile is never half read; a
damaged entry (a truncated archive, a missing file) is set aside and built again, with a
:class:`~cosim.errors.BuildCacheWarning`. The newest :data:`KEPT_ENTRIES` entries are kept.
"""
import contextlib
import errno
import hashlib
import json
import os
import shutil
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from .. import catalog
from ..catalog import PARAMETER_SETS, parse_fmi, parse_use
from ..errors import BuildCacheWarning
from ..files import CACHE_VARIABLE, cache_folder, file_digest, files_in_place, prune_entries, set_aside
from ..fmu import sources
from ..fmu.portable import c_compiler, shared_libpython
from ..version import installed_version
from . import packaging, ssd, ssv
from .ssd import SSD_TEMPLATE, SSP_NAME

ENTRY_RECORD = "entry.json"
KEY_LENGTH = 32           # hexadecimal digits of the SHA-256 an entry is named by
FORMAT = 1                # the layout of an entry; a new layout gives every key anew
KEPT_ENTRIES = 8          # about 40 MB each (FMUs carrying CPython): the default and a few variant choices
KEPT_KEYS = 256           # memo files of 33 bytes
BUILDER_CODE_SUFFIXES = (".py", ".c", ".h")
# the packages whose code goes into an FMU or the .ssp (pythonfmu's Python side, the SSD's writer)
BUILD_PACKAGES = ("pythonfmu", "pythonfmu3", "lxml")


@dataclass(frozen=True)
class Build:
    """A built system: its .ssp, the cache key, whether the cache gave it, the entry, and
    the .ssp's SHA-256."""
    ssp: Path
    key: str
    from_cache: bool
    entry: Optional[Path] = None
    ssp_sha256: Optional[str] = None

    def provenance(self):
        """What a manifest records of the build."""
        return {"from_cache": self.from_cache, "key": self.key,
                "cache_entry": str(self.entry) if self.entry else None}


def cached_build(out_dir, use=None, fmi=None, rebuild=False, fmus=False):
    """The .ssp of ``use`` and ``fmi`` (as :func:`cosim.system.packaging.build` takes them)
    in ``out_dir``, copied from the cache, or built, stored and copied; with ``fmus`` the
    FMUs too, in ``out_dir/fmus``. ``rebuild``: build afresh and replace the entry.
    Returns a :class:`Build`. A cache folder that cannot be written is warned of, and the
    system is built into ``out_dir`` without it."""
    out_dir = Path(out_dir)
    choices, versions = parse_use(use), parse_fmi(fmi)
    builds = cache_folder() / "builds"
    inputs, key = entry_key(choices, versions, builds.parent / "keys")
    entry = builds / key
    wanted = _wanted(choices, fmus)
    found = None if rebuild else _read_entry(entry, wanted)
    from_cache = found is not None
    if not from_cache:
        try:
            found = _store(builds, key, inputs or build_inputs(choices, versions), use, fmi, replace=rebuild)
        except OSError as error:
            warnings.warn(f"build cache {builds} ({CACHE_VARIABLE}): cannot store the build "
                          f"({error.strerror or error}); built without the cache", BuildCacheWarning, stacklevel=2)
            ssp = packaging.build(out_dir, use=use, fmi=fmi)
            return Build(ssp, key, False, ssp_sha256=file_digest(ssp))
    files, digests = found
    _write_out(out_dir, {name: files[name] for name in wanted})
    return Build(out_dir / SSP_NAME, key, from_cache, entry, digests[SSP_NAME])


def _wanted(choices, fmus):
    """The entry's files a caller takes: the .ssp, and the FMUs built (not a user's own)."""
    names = [SSP_NAME]
    if fmus:
        names += sorted(f"fmus/{c.recipe.identifier}.fmu" for c in choices.values() if c.recipe is not None)
    return names


# -- the key ----------------------------------------------------------------------------
def entry_key(choices, versions, memo):
    """(the inputs, or None when the key came from ``memo``; the key) of ``choices`` in
    FMI ``versions``. Finding the files an FMU bundles reads every module it imports
    (a tenth of a second for the five); the key is the same for the same model package,
    so ``memo`` (a folder) maps a digest of the whole package and the other inputs to it."""
    quick = _digest(build_inputs(choices, versions, bundled=False))
    with contextlib.suppress(OSError, UnicodeDecodeError):
        known = (memo / quick).read_text(encoding="ascii").strip()
        if len(known) == KEY_LENGTH and all(c in "0123456789abcdef" for c in known):
            return None, known
    inputs = build_inputs(choices, versions)
    key = _digest(inputs)
    with contextlib.suppress(OSError):  # without the memo the next run only takes longer
        memo.mkdir(parents=True, exist_ok=True)
        with files_in_place({"key": memo / quick}) as (hidden, _):
            hidden["key"].write_text(key + "\n", encoding="ascii")
    return inputs, key


def _digest(inputs):
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode("utf-8")).hexdigest()[:KEY_LENGTH]


def build_inputs(choices, versions, bundled=True):
    """Everything that goes into the build of ``choices`` ({block: Choice}) in FMI
    ``versions`` ({block: 2 or 3}), as a JSON-ready dict the key is the hash of; with
    ``bundled`` False every file of the model package instead of the ones each FMU bundles."""
    blocks = {block: _block_inputs(choice, versions[block], bundled) for block, choice in sorted(choices.items())}
    if not bundled:
        blocks["model package"] = _digests({path.relative_to(sources.SOURCE_ROOT).as_posix(): path
                                            for path in sources.SOURCE_ROOT.rglob("*")
                                            if path.is_file() and "__pycache__" not in path.parts})
    return {
        "format": FORMAT,
        "blocks": blocks,
        "builder": _digests(_builder_files()),
        "parameter_sets": list(PARAMETER_SETS),
        "python": {"version": sys.version, "executable": sys.executable,
                   "libpython": _file_stamp(shared_libpython())},
        "packages": {name: installed_version(name) for name in BUILD_PACKAGES},
        "compiler": _file_stamp(c_compiler()),
    }


def _block_inputs(choice, fmi, bundled=True):
    if choice.recipe is None:  # a user's FMU, packaged as it is
        return {"fmu": choice.fmu.name, "sha256": _sha256(choice.fmu.read_bytes())}
    if not bundled:
        return {"variant": choice.name, "fmi": fmi}
    bundled = {f"fmus/{name}": sources.SOURCE_ROOT / name for name in sources.bundled_files(choice.recipe, fmi)}
    return {"variant": choice.name, "fmi": fmi, "sources": _digests(bundled)}


def _builder_files():
    """{name: path} of the code that builds an FMU and packages the .ssp, the SSD template included."""
    cosim_root = Path(catalog.__file__).parent
    fmu_code = Path(sources.__file__).parent
    paths = [path for path in sorted(fmu_code.iterdir()) if path.suffix in BUILDER_CODE_SUFFIXES]
    paths += [Path(module.__file__) for module in (catalog, packaging, ssd, ssv)] + [Path(__file__)]
    files = {f"cosim/{path.relative_to(cosim_root).as_posix()}": path for path in paths}
    files["ssp/SystemStructure.ssd"] = SSD_TEMPLATE
    return files


def _digests(files):
    return {name: _sha256(Path(path).read_bytes()) for name, path in sorted(files.items())}


def _sha256(data):
    return hashlib.sha256(data).hexdigest()


def _file_stamp(path):
    """{path, size, mtime_ns} of a file (the libpython, the compiler), None when there is none."""
    if not path:
        return None
    status = os.stat(path)
    return {"path": str(path), "size": status.st_size, "mtime_ns": status.st_mtime_ns}


# -- reading an entry -------------------------------------------------------------------
def _read_entry(entry, names):
    """({name: bytes} of ``names`` in ``entry``, each checked against the entry's record;
    {name: SHA-256} of the record), or None when there is no entry, or it was damaged
    (then set aside, with a warning)."""
    try:
        folder = os.open(entry, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:  # none yet (or no readable folder): built afresh
        return None
    try:  # every file is opened in the folder opened above, even if it is renamed meanwhile
        try:
            record = json.loads(_read_at(folder, ENTRY_RECORD))
            files = {name: _read_at(folder, name) for name in names}
            damaged = [name for name, data in files.items() if _sha256(data) != record["files"].get(name)]
            problem = f"{', '.join(damaged)} differs from its checksum" if damaged else None
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as error:
            problem = f"{getattr(error, 'strerror', None) or error}"
        if problem is None:
            with contextlib.suppress(OSError):
                os.utime(ENTRY_RECORD, dir_fd=folder)  # recently used: kept by the pruning
            return files, record["files"]
        if _is_same_folder(entry, folder):  # not one removed or replaced by another run meanwhile
            warnings.warn(f"build cache entry {entry} is damaged ({problem}); building it again",
                          BuildCacheWarning, stacklevel=3)
            set_aside(entry)
        return None
    finally:
        os.close(folder)


def _read_at(folder, name):
    handle = os.open(name, os.O_RDONLY, dir_fd=folder)
    with os.fdopen(handle, "rb") as file:
        return file.read()


def _is_same_folder(path, folder):
    try:
        here, opened = os.stat(path), os.fstat(folder)
    except OSError:
        return False
    return (here.st_dev, here.st_ino) == (opened.st_dev, opened.st_ino)


# -- storing an entry -------------------------------------------------------------------
def _store(builds, key, inputs, use, fmi, replace):
    """Build into a hidden folder of ``builds``, record it, rename it to ``builds/key``;
    returns ({name: bytes} of what was built (this run's own build, whichever run's entry
    stands), {name: SHA-256}). ``replace``: an existing entry is set aside first."""
    builds.mkdir(parents=True, exist_ok=True)
    aside = Path(tempfile.mkdtemp(dir=builds, prefix=f".{key}.", suffix=".partial"))
    try:
        packaging.build(aside, use=use, fmi=fmi)
        names = [SSP_NAME] + sorted(f"fmus/{path.name}" for path in (aside / "fmus").glob("*.fmu"))
        files = {name: (aside / name).read_bytes() for name in names}
        record = {"key": key, "files": {name: _sha256(data) for name, data in files.items()}, "inputs": inputs}
        (aside / ENTRY_RECORD).write_text(json.dumps(record, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        if replace:
            set_aside(builds / key)
        try:
            os.rename(aside, builds / key)
        except OSError as error:
            if error.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                raise
            # another run stored the same key first: the same build, so its entry stands
        prune_entries(builds, ENTRY_RECORD, KEPT_ENTRIES)
        _prune_memo(builds.parent / "keys")
        return files, record["files"]
    finally:
        shutil.rmtree(aside, ignore_errors=True)


def _prune_memo(memo):
    """Keep the memo's :data:`KEPT_KEYS` newest keys (a model package edited often leaves many)."""
    with contextlib.suppress(OSError):
        known = sorted(((path.stat().st_mtime, path) for path in memo.iterdir()), reverse=True)
        for _, path in known[KEPT_KEYS:]:
            with contextlib.suppress(OSError):
                path.unlink()


def _write_out(out_dir, files):
    """The checked bytes into ``out_dir``, each file written aside and renamed into place."""
    for name in files:
        (out_dir / name).parent.mkdir(parents=True, exist_ok=True)
    with files_in_place({name: out_dir / name for name in files}) as (hidden, _):
        for name, data in files.items():
            hidden[name].write_bytes(data)
