"""The CPython an FMU carries, so that it runs on a machine with no Python at all.

``uuv-cosim build`` (``--python bundled``, the default) puts into each FMU, under
``resources/python-runtime/``:

- ``lib/libpython3.X.so.1.0``: the building interpreter's shared library, stripped;
- ``lib/python3X.zip``: the standard-library modules the FMU loads, found by running
  its Python side (:mod:`cosim.fmu.runtime_probe`: interpreter start-up, pythonfmu's
  Python side, the block's model, the FMI calls of a short run), plus the whole
  ``encodings`` package (a host's locale may ask for any codec), as the interpreter's
  own compiled files;
- ``lib/python3.X/lib-dynload/``: the extension modules among them, stripped, and in
  ``lib/`` the libraries beyond glibc those need (the loader loads them first);
- ``LICENSE.txt`` (CPython's licence) and ``RUNTIME.txt``: what was taken from where,
  with versions and licences.

The loader (``pythonfmu_loader.c``, ``loader_bundled.c``) starts that interpreter
isolated when the host process has none; a host with an interpreter of its own runs
the FMU on it. ``--python system`` leaves the runtime out (:mod:`cosim.fmu.portable`).
"""
import functools
import hashlib
import importlib.util
import io
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

from .archive import ZIP_DATE

RUNTIME_FOLDER = "python-runtime"  # under the FMU's resources/: not an importable name, never a package
PROBE = Path(__file__).with_name("runtime_probe.py")
GLIBC = ("linux-vdso.so", "ld-linux", "libc.so", "libm.so", "libpthread.so", "libdl.so", "librt.so", "libutil.so")
# extension modules whose importers fall back without them, left out for the library they
# would drag in: {module: (library, the modules its importer falls back on)}. hashlib uses
# its built-in hashes (and logs an error for each one missing), shutil and zipfile do
# without bzip2 and xz
OPTIONAL_EXTENSIONS = {
    "_hashlib": ("libcrypto (OpenSSL)", ("_md5", "_sha1", "_sha256", "_sha512", "_sha3", "_blake2")),
    "_ssl": ("libssl (OpenSSL)", ()), "_bz2": ("libbz2", ()), "_lzma": ("liblzma", ())}
LIBRARY_LICENCES = {"libz.so": "Zlib", "libuuid.so": "BSD-3-Clause", "libffi.so": "MIT", "libexpat.so": "MIT"}
ALWAYS_PACKAGES = ("encodings",)
VERSION = f"{sys.version_info.major}.{sys.version_info.minor}"
ZIP_NAME = f"lib/python{sys.version_info.major}{sys.version_info.minor}.zip"
DYNLOAD = f"lib/python{VERSION}/lib-dynload"


def needed_in_a_python_host(name):
    """Whether an FMU's file ``name`` is used in a process that has its own interpreter
    (fmpy, our master): all but the carried runtime, which such a process never starts."""
    return not name.startswith(f"resources/{RUNTIME_FOLDER}/")


def stdlib_folder():
    return Path(sysconfig.get_paths()["stdlib"])


def dynload_folder():
    return Path(sysconfig.get_config_var("DESTSHARED") or stdlib_folder() / "lib-dynload")


def probe_modules(entries, fmi):
    """``[(module name, origin)]`` of every module an FMU of ``{name: bytes}`` entries loads
    on this interpreter, by running its Python side in an isolated child process."""
    resource_entries = tuple(sorted((name, data) for name, data in entries.items() if name.startswith("resources/")))
    return _probe(resource_entries, fmi)


@functools.lru_cache(maxsize=64)
def _probe(resource_entries, fmi):
    with tempfile.TemporaryDirectory(prefix="uuv_cosim_probe_") as tmp:
        for name, data in resource_entries:
            target = Path(tmp, name)
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        done = subprocess.run([sys.executable, "-I", "-S", str(PROBE), str(Path(tmp, "resources")), str(fmi)],
                              capture_output=True, text=True, cwd=tmp)
    if done.returncode != 0:
        raise RuntimeError(f"running the FMU's Python side to find the modules it needs failed "
                           f"({PROBE.name}, exit {done.returncode}):\n{done.stderr}")
    modules = []
    for line in done.stdout.splitlines():
        name, origin, _kind = line.split("\t")
        if origin != "-":
            modules.append((name, origin))
    return tuple(modules)


def _compiled_source(path):
    """The interpreter's own compiled file of ``path`` when it is current, else a fresh
    compilation (an unchecked hash-based pyc: zipimport runs it as it is)."""
    cached = Path(importlib.util.cache_from_source(str(path)))
    source = path.read_bytes()
    if cached.is_file():
        data = cached.read_bytes()
        stat = path.stat()
        header_ok = (len(data) > 16 and data[:4] == importlib.util.MAGIC_NUMBER and data[4:8] == b"\0\0\0\0"
                     and int.from_bytes(data[8:12], "little") == int(stat.st_mtime) & 0xFFFFFFFF
                     and int.from_bytes(data[12:16], "little") == stat.st_size & 0xFFFFFFFF)
        if header_ok:
            return data
    code = compile(source, str(path), "exec", dont_inherit=True)
    return importlib._bootstrap_external._code_to_hash_pyc(code, importlib.util.source_hash(source), False)


def _standard_library(modules):
    """``({zip name: source path}, {extension file name: path})`` of the modules that come
    from this interpreter's standard library."""
    stdlib, dynload = stdlib_folder().resolve(), dynload_folder().resolve()
    sources, extensions = {}, {}
    for name, origin in modules:
        path = Path(origin).resolve()
        if path.parent == dynload:
            if name in OPTIONAL_EXTENSIONS:
                for fallback in OPTIONAL_EXTENSIONS[name][1]:
                    found = sorted(dynload.glob(f"{fallback}.*.so"))
                    extensions.update((file.name, file) for file in found)
            else:
                extensions[path.name] = path
        elif path.suffix == ".py" and path.is_relative_to(stdlib) and "site-packages" not in path.parts:
            sources[path.relative_to(stdlib).with_suffix(".pyc").as_posix()] = path
    for package in ALWAYS_PACKAGES:
        for path in sorted((stdlib / package).rglob("*.py")):
            sources[path.relative_to(stdlib).with_suffix(".pyc").as_posix()] = path
    return sources, extensions


@functools.lru_cache(maxsize=32)
def _stripped(path):
    """The bytes of a shared library without its symbol tables (``strip``; as it is without one)."""
    strip = shutil.which("strip")
    if strip is None:
        return Path(path).read_bytes()
    with tempfile.TemporaryDirectory(prefix="uuv_cosim_strip_") as tmp:
        target = Path(tmp, Path(path).name)
        subprocess.run([strip, "--strip-unneeded", "-o", str(target), str(path)], check=True, capture_output=True)
        return target.read_bytes()


def _needed_libraries(paths):
    """{soname: path} of the libraries beyond glibc that the shared objects ``paths`` need."""
    return dict(_libraries_of(tuple(sorted(str(path) for path in paths))))


@functools.lru_cache(maxsize=16)
def _libraries_of(paths):
    if not paths:
        return ()
    done = subprocess.run(["ldd", *paths], capture_output=True, text=True)  # one call: ldd takes many files
    needed = []
    for line in done.stdout.splitlines():
        name, arrow, rest = line.strip().partition(" => ")
        if arrow and not name.startswith(GLIBC) and rest.split(" (")[0].startswith("/"):
            needed.append((name, Path(rest.split(" (")[0])))
    return tuple(sorted(set(needed)))


def _zip(files):
    buffer = io.BytesIO()
    # stored, not deflated: zipimport then needs no zlib, and the FMU's own archive compresses it
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as archive:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.external_attr = 0o644 << 16
            archive.writestr(info, files[name])
    return buffer.getvalue()


@functools.lru_cache(maxsize=32)
def _licence_text(library):
    """The copyright file of the Debian package that holds ``library`` (its licence), or None."""
    query = shutil.which("dpkg-query")
    if query is None:
        return None
    path = str(Path(library).resolve())
    # with merged /usr, dpkg may know the file under /lib
    candidates = [path, path.removeprefix("/usr")] if path.startswith("/usr/lib/") else [path]
    package = ""
    for candidate in candidates:
        done = subprocess.run([query, "-S", candidate], capture_output=True, text=True)
        if done.returncode == 0:
            package = done.stdout.partition(":")[0].strip()
            break
    copyright_file = Path("/usr/share/doc", package, "copyright")
    return copyright_file.read_bytes() if package and copyright_file.is_file() else None


def carried_libraries(files, libpython):
    """The runtime's libraries beyond libpython (``lib/<soname>``), which the loader loads first."""
    folder = f"{RUNTIME_FOLDER}/lib/"
    return [name for name in sorted(files) if name.startswith(folder) and "/" not in name[len(folder):]
            and ".so" in name and name != folder + Path(libpython).name]


def runtime_files(modules, libpython):
    """``{path under resources/: bytes}`` of the runtime for the probed ``modules``."""
    sources, extensions = _standard_library(modules)
    return dict(_runtime_files(tuple(sorted(sources.items())), tuple(sorted(extensions.items())), str(libpython)))


@functools.lru_cache(maxsize=16)
def _runtime_files(sources, extensions, libpython):
    sources, extensions = dict(sources), dict(extensions)
    libraries = _needed_libraries(extensions.values())
    root = RUNTIME_FOLDER
    files = {f"{root}/lib/{Path(libpython).name}": _stripped(libpython),
             f"{root}/{ZIP_NAME}": _zip({name: _compiled_source(path) for name, path in sources.items()})}
    files.update({f"{root}/{DYNLOAD}/{name}": _stripped(path) for name, path in sorted(extensions.items())})
    files.update({f"{root}/lib/{soname}": _stripped(path) for soname, path in sorted(libraries.items())})
    for soname, path in sorted(libraries.items()):
        if (text := _licence_text(path)) is not None:
            files[f"{root}/licences/{soname}.txt"] = text
    licence = stdlib_folder() / "LICENSE.txt"
    if licence.is_file():
        files[f"{root}/LICENSE.txt"] = licence.read_bytes()
    files[f"{root}/RUNTIME.txt"] = _record(sources, extensions, libraries, libpython, files).encode("utf-8")
    return tuple(sorted(files.items()))


def _record(sources, extensions, libraries, libpython, files):
    def digest(name):
        return hashlib.sha256(files[f"{RUNTIME_FOLDER}/{name}"]).hexdigest()[:16]

    lines = [
        "# The CPython this FMU carries, started by the uuv-cosim loader in a host without Python",
        f"python = CPython {sys.version.split()[0]} ({sys.version.split(' ', 1)[1]}), from {sys.base_prefix}",
        "licence = PSF-2.0 (CPython's LICENSE.txt, beside this file)",
        f"libpython = lib/{Path(libpython).name} (stripped from {libpython}; "
        f"sha256 {digest('lib/' + Path(libpython).name)}...)",
        f"standard library = {ZIP_NAME}: {len(sources)} compiled modules (found by running this FMU, "
        f"and the packages {', '.join(ALWAYS_PACKAGES)}); sha256 {digest(ZIP_NAME)}...",
        f"extension modules = {DYNLOAD}: {', '.join(sorted(extensions)) or 'none'}",
        "left out = " + ", ".join(f"{name} (needs {library}; its importers do without it)"
                                  for name, (library, _) in OPTIONAL_EXTENSIONS.items()),
    ]
    for soname, path in sorted(libraries.items()):
        licence = next((value for prefix, value in LIBRARY_LICENCES.items() if soname.startswith(prefix)),
                       "that of the system package it came from")
        text = f", its text in licences/{soname}.txt" if f"{RUNTIME_FOLDER}/licences/{soname}.txt" in files else ""
        lines.append(f"library = lib/{soname} (from {path.resolve()}; licence {licence}{text})")
    return "\n".join([*lines, ""])


def bundled_config(files, libpython):
    """The text of ``resources/uuv_cosim_python.cfg`` for an FMU carrying the runtime
    ``files`` (paths relative to resources/, so the FMU runs from any folder)."""
    root = RUNTIME_FOLDER
    preload = carried_libraries(files, libpython)
    lines = [
        "# The Python that the uuv-cosim loader (the FMU's Linux binary) starts in a host without Python",
        "# of its own: the CPython this FMU carries in resources/python-runtime/ (RUNTIME.txt says which),",
        "# started isolated (no PYTHON* variables, no site-packages). A host with Python runs the FMU on its",
        "# own interpreter. UUV_COSIM_LIBPYTHON (another libpython) overrides this file. Paths are relative",
        "# to the FMU's resources folder. Written by `uuv-cosim build`.",
        "runtime = bundled",
        f"python = {sys.version.split()[0]}",
        f"libpython = {root}/lib/{Path(libpython).name}",
        f"home = {root}",
        f"pythonpath = {root}/{ZIP_NAME} {root}/{DYNLOAD}",
    ]
    if preload:
        lines.append("preload = " + " ".join(preload))
    return "\n".join([*lines, ""])
