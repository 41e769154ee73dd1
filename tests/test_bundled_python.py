"""The FMUs that carry their own CPython (``uuv-cosim build``, the default) on a machine
with no Python at all.

The machine is a bubblewrap sandbox (apt ``bubblewrap``): ``/usr`` read-only with every
Python hidden (``/usr/lib/python3*`` and ``/usr/local`` empty, every ``libpython3*`` and
``/usr/bin/python*`` an empty file), nothing of this machine's interpreter or virtual
environments (they live outside ``/usr``), an empty environment, and only the test's own
folder. The hosts are C and C++ programs (libcosim's C API, ecos's CLI and C API, the
FMI 2.0 and 3.0 hosts of ``tests/hosts/``), copied into that folder with the libraries
they ship. Results are compared with our master and with fmpy in this process.
"""
import functools
import os
import shutil
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from test_portable import (
    BLOCK_OUTPUT,
    STEP,
    STOP,
    compile_hosts,
    read_ecos_csv,
    run_clean,
    run_in_the_static_python_host,
    site_packages,
    under_valgrind,
    unpack,
    values_printed,
)

import cosim
from cosim.catalog import DEFAULT_VARIANTS, VARIANTS
from cosim.cli import main as cli
from cosim.fmu import portable, runtime
from cosim.fmu.build import build_fmu

MAX_FMU_BYTES = 8 * 1024 * 1024


@functools.lru_cache(maxsize=1)
def hidden_python_files():
    """Every Python under /usr (Debian's, and any a package brings along): the folders of its
    standard library, to empty, and its libraries and executables, to blank, in the sandbox."""
    found = subprocess.run(["find", "/usr", "(", "-name", "libpython3*", "-o", "-path", "*/bin/python3*", ")",
                            "-type", "f", "-print", "-o", "-type", "d", "-path", "*/lib/python3*", "-prune", "-print"],
                           capture_output=True, text=True).stdout.split()
    folders = sorted({p for p in found if os.path.isdir(p)})
    files = sorted({p for p in found if os.path.isfile(p) and not any(p.startswith(f + "/") for f in folders)})
    return folders, files


def sandbox(command, *folders, environment=None):
    """``command`` as run in the sandbox, with ``folders`` (read-write) its only files beyond /usr."""
    bwrap = shutil.which("bwrap")
    assert bwrap, "the test needs bubblewrap (apt-get install bubblewrap; .ci/run installs it)"
    hidden_folders, hidden_files = hidden_python_files()
    arguments = [bwrap, "--ro-bind", "/usr", "/usr", "--symlink", "usr/lib", "/lib", "--symlink", "usr/lib64",
                 "/lib64", "--symlink", "usr/bin", "/bin", "--symlink", "usr/sbin", "/sbin", "--proc", "/proc",
                 "--dev", "/dev", "--tmpfs", "/tmp", "--tmpfs", "/usr/local", "--die-with-parent", "--clearenv",
                 "--setenv", "PATH", "/usr/bin:/bin"]
    for folder in hidden_folders:
        arguments += ["--tmpfs", folder]
    for file in hidden_files:
        arguments += ["--ro-bind", "/dev/null", file]
    for name, value in (environment or {}).items():
        arguments += ["--setenv", name, str(value)]
    for folder in folders:
        arguments += ["--bind", str(folder), str(folder)]
    return [*arguments, *[str(c) for c in command]]


def run_sandboxed(command, cwd, *folders, environment=None, check=True):
    done = subprocess.run(sandbox(command, cwd, *folders, environment=environment), cwd=cwd,
                          capture_output=True, text=True, timeout=600)
    if check:
        assert done.returncode == 0, f"{command[0]} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}"
    return done


@pytest.fixture(scope="module")
def place(tmp_path_factory):
    """The sandbox's only folder: the build, the hosts and their libraries."""
    return tmp_path_factory.mktemp("no_python_machine")


@pytest.fixture(scope="module")
def built(place):
    out = place / "build"
    ssp = cosim.build(out)
    return ssp, {block: out / "fmus" / f"{VARIANTS[block][variant].identifier}.fmu"
                 for block, variant in DEFAULT_VARIANTS.items()}


@pytest.fixture(scope="module")
def hosts(place):
    """The C hosts, compiled against copies of the libraries the wheels ship, inside ``place``."""
    out = place / "hosts"
    out.mkdir()
    libcosimc = out / "libcosimc"
    shutil.copytree(site_packages("libcosimpy") / "libcosimc", libcosimc)
    ecos_binaries = out / "ecos_binaries"
    shutil.copytree(site_packages("ecospy") / "binaries", ecos_binaries)
    ecos = ecos_binaries / "ecos"
    ecos.chmod(ecos.stat().st_mode | stat.S_IXUSR)  # the wheel ships the CLI without its execute bit
    return compile_hosts(out, libcosimc, ecos_binaries, ecos)


@pytest.fixture(scope="module")
def ours(built):
    ssp, _ = built
    return cosim.run("dive", stop_time=STOP, algorithm="jacobi", ssp=ssp).results


def instantiate(hosts, unpacked, place, *steps, check=True):
    """The FMI 2.0 C host in the sandbox: instantiate, or with ``steps`` also run, free and unload."""
    folder, identifier, guid = unpacked
    return run_sandboxed([hosts["instantiate"], folder, identifier, guid, *steps], folder, place, check=check)


def test_the_sandbox_has_no_python(hosts, place):
    """The control: no interpreter, no libpython, not this machine's, in the sandbox."""
    probe = (f"[ -e {sys.base_prefix} ] && echo found {sys.base_prefix}; "
             f"[ -e {sys.prefix} ] && echo found {sys.prefix}; "
             "find -L /usr /tmp -type f -size +0 \\( -name 'libpython3*.so*' -o -name os.py "
             "-o -name 'python3*' ! -name '*-config' -path '*/bin/*' \\) 2>/dev/null; echo checked")
    done = run_sandboxed(["/bin/sh", "-c", probe], place)
    assert done.stdout.strip() == "checked", done.stdout


def test_a_lean_fmu_in_the_sandbox_says_it_finds_no_python(hosts, place, tmp_path_factory):
    """``--python system`` FMUs need a Python on the machine: here a message and NULL, no crash."""
    lean = build_fmu(VARIANTS["fins"][DEFAULT_VARIANTS["fins"]], place / "lean", python="system")
    printed = instantiate(hosts, unpack(lean, place / "lean_unpacked"), place).stdout
    assert "instance: NULL" in printed
    assert f"uuv-cosim loader: cannot load libpython '{portable.shared_libpython()}'" in printed


def test_dive_ssp_in_the_libcosim_c_host_equals_our_jacobi_run(built, hosts, ours, place):
    ssp, _ = built
    printed = values_printed(run_sandboxed([hosts["libcosim"], "ssp", ssp, STEP, STOP, "vehicle.depth"],
                                           place).stdout)
    assert ours["time"][-1] == STOP
    assert abs(printed["vehicle.depth"] - ours["vehicle.depth"][-1]) <= 1e-9
    assert abs(printed["vehicle.depth"] - 0.4) < 1e-3  # the dive did happen


def test_dive_ssp_in_the_ecos_c_api_equals_our_jacobi_run(built, hosts, ours, place):
    ssp, _ = built
    # ecos steps while t < stop with t accumulated as t + h: ask for half a step more to land on 30 s
    printed = values_printed(run_sandboxed([hosts["ecos_c"], ssp, STEP, STOP + STEP / 2, "vehicle::depth"],
                                           place).stdout)
    assert printed["time"] == pytest.approx(STOP, abs=1e-9)
    assert abs(printed["vehicle::depth"] - ours["vehicle.depth"][-1]) <= 1e-9


def test_dive_ssp_in_the_ecos_cli(built, hosts, ours, place):
    """ecos runs on and writes zeros when an FMU fails to instantiate: its stderr must be clean."""
    folder = place / "ecos_cli"
    folder.mkdir()
    ssp = folder / built[0].name
    shutil.copy2(built[0], ssp)
    done = run_sandboxed([hosts["ecos"], "simulate", "--path", ssp, "--stepSize", STEP, "--stopTime", STOP,
                          "-l", "warn"], folder, place)
    assert "uuv-cosim loader" not in done.stderr, done.stderr
    table = read_ecos_csv(ssp.with_suffix(".csv"))
    assert len(table["time"]) == int(round(STOP / STEP))
    np.testing.assert_allclose(table["vehicle.depth"], ours["vehicle.depth"][:-1], rtol=0, atol=5e-7)


@pytest.mark.parametrize("block", sorted(BLOCK_OUTPUT))
def test_each_fmu_alone_in_the_sandbox_equals_fmpy(built, hosts, block, place):
    import fmpy

    fmu = built[1][block]
    output = BLOCK_OUTPUT[block]
    printed = values_printed(run_sandboxed([hosts["libcosim"], "fmu", fmu, STEP, 1.0, output], place).stdout)
    # the same FMU in fmpy, in this process: the loader runs it on this interpreter
    reference = fmpy.simulate_fmu(str(fmu), stop_time=1.0, step_size=STEP, output=[output])
    assert printed[output] == pytest.approx(reference[output][-1], abs=1e-12)


@pytest.mark.parametrize("block, output, inputs", [
    ("vehicle", "depth", {"fin_Z": 0.684, "fin_M": 0.01}), ("fins", "Z", {"Phi_bias_LF": 20.0})])
def test_an_fmi3_fmu_in_the_sandbox_equals_fmpy(hosts, place, block, output, inputs):
    import fmpy

    fmu = build_fmu(VARIANTS[block][DEFAULT_VARIANTS[block]], place / "fmi3", fmi=3)
    description = read_model_description(fmu)
    references = {v.name: v.valueReference for v in description.modelVariables}
    folder = place / f"fmi3_{block}"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    printed = values_printed(run_sandboxed(
        [hosts["fmi3"], folder, fmu.stem, description.instantiationToken, 0.0, STEP, 1.0, references[output],
         *[f"{references[name]}={value!r}" for name, value in inputs.items()]], folder, place).stdout)
    reference = fmpy.simulate_fmu(str(fmu), stop_time=1.0, step_size=STEP, start_values=inputs, output=[output])
    assert list(printed.values())[-1] == pytest.approx(reference[output][-1], abs=1e-12)


def test_an_fmu_moved_to_another_folder_runs(built, hosts, place):
    """The runtime's paths are relative to the FMU's resources: nothing names the build's folder."""
    folder, identifier, guid = unpack(built[1]["vehicle"], place / "first_folder")
    moved = place / "elsewhere" / "deeper"
    moved.parent.mkdir()
    folder.rename(moved)
    assert str(place / "build") not in (moved / portable.CONFIG_ENTRY).read_text()
    printed = instantiate(hosts, (moved, identifier, guid), place, 100).stdout
    assert "instance: created" in printed and "steps: 100, status: OK" in printed, printed


def test_the_machines_python_variables_do_not_reach_the_fmus_python(built, hosts, place):
    """Isolated: PYTHONHOME, PYTHONPATH (onto a broken encodings package), PYTHONSTARTUP and a
    virtual environment first on PATH change nothing."""
    broken = place / "broken_path"
    (broken / "encodings").mkdir(parents=True)
    (broken / "encodings" / "__init__.py").write_text("raise ImportError('the machine's PYTHONPATH was used')\n")
    folder, identifier, guid = unpack(built[1]["fins"], place / "isolated_fins")
    environment = {"PYTHONHOME": "/nonexistent", "PYTHONPATH": broken, "PYTHONSTARTUP": broken / "none.py",
                   "PATH": f"{Path(sys.executable).parent}:/usr/bin:/bin", "VIRTUAL_ENV": sys.prefix}
    done = run_sandboxed([hosts["instantiate"], folder, identifier, guid, 10], folder, place, broken,
                         environment=environment)
    assert "instance: created" in done.stdout and "steps: 10, status: OK" in done.stdout, done.stdout + done.stderr


def test_a_preloaded_libpython_is_used_by_a_bundled_fmu(built, hosts, tmp_path):
    """With LD_PRELOAD=<a libpython> (outside the sandbox: this machine's) there is already a
    Python in the process: the loader starts that one (a second libpython beside it would
    bind pythonfmu's binary and the extension modules to whichever comes first)."""
    folder, identifier, guid = unpack(built[1]["fins"], tmp_path / "fins")
    printed = run_clean([hosts["instantiate"], folder, identifier, guid, 10], folder,
                        LD_PRELOAD=portable.shared_libpython())
    assert "instance: created" in printed and "steps: 10, status: OK" in printed


def test_a_statically_linked_python_host_maps_no_libpython(built, tmp_path):
    """Debian's /usr/bin/python3 (libpython linked in) runs the FMU on its own interpreter:
    the FMU's carried libpython is not loaded beside it."""
    run_in_the_static_python_host(built[1]["vehicle"], tmp_path)


def test_the_fmus_own_libpython_preloaded_in_the_sandbox(built, hosts, place):
    folder, identifier, guid = unpack(built[1]["fins"], place / "preloaded_fins")
    own = folder / "resources" / runtime.RUNTIME_FOLDER / "lib" / Path(portable.shared_libpython()).name
    done = run_sandboxed([hosts["instantiate"], folder, identifier, guid, 10], folder, place,
                         environment={"LD_PRELOAD": own})
    assert "instance: created" in done.stdout and "steps: 10, status: OK" in done.stdout, done.stdout + done.stderr


def runtime_part(folder, *parts):
    return folder.joinpath("resources", runtime.RUNTIME_FOLDER, *parts)


def remove_zip(folder):
    runtime_part(folder, runtime.ZIP_NAME).unlink()
    return f"the FMU's Python runtime is incomplete: {runtime_part(folder, runtime.ZIP_NAME)} is missing"


def corrupt_zip(folder):
    runtime_part(folder, runtime.ZIP_NAME).write_bytes(b"not a zip archive")
    return "the FMU's own Python ('"


def remove_math(folder):
    for module in runtime_part(folder, runtime.DYNLOAD).glob("math.*.so"):
        module.unlink()
    return "cannot import the FMU's module"


def truncate_libpython(folder):
    library = runtime_part(folder, "lib", Path(portable.shared_libpython()).name)
    library.write_bytes(library.read_bytes()[:4096])  # dlopen would map past the end: SIGBUS in the host
    return f"the FMU's Python runtime is damaged: '{library}' is not a whole 64-bit shared library"


def remove_a_preloaded_library(folder):
    library = next(runtime_part(folder, "lib").glob("libz.so*"))
    library.unlink()
    return f"the FMU's Python runtime is incomplete: {library} is missing"


@pytest.mark.parametrize("damage", [remove_zip, corrupt_zip, remove_math, truncate_libpython,
                                    remove_a_preloaded_library])
def test_a_damaged_runtime_is_a_logged_error_and_null_not_an_exit(built, hosts, place, damage):
    """Each a message through the FMI logger and a NULL instance; the host goes on to exit 0."""
    folder, identifier, guid = unpack(built[1]["fins"], place / f"damaged_{damage.__name__}")
    message = damage(folder)
    done = instantiate(hosts, (folder, identifier, guid), place, 1, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "instance: NULL" in done.stdout
    assert "category=logStatusError: uuv-cosim loader: " in done.stdout
    assert message in done.stdout, done.stdout


@pytest.mark.parametrize("block", sorted(BLOCK_OUTPUT))
def test_each_fmu_in_a_c_host_under_valgrind(built, hosts, block, tmp_path):
    """Load, start the carried Python, run, free, unload, exit: no invalid read or write, no
    jump on an uninitialised value, with nothing suppressed."""
    folder, identifier, guid = unpack(built[1][block], tmp_path / block)
    status, printed, report = under_valgrind([hosts["instantiate"], folder, identifier, guid, 10], folder)
    assert "instance: created" in printed and "steps: 10, status: OK" in printed, report
    assert status == 0 and "ERROR SUMMARY: 0 errors from 0 contexts (suppressed: 0" in report, report


def test_every_fmu_carries_a_runtime_within_8_mb(built, place):
    fmi3 = [build_fmu(VARIANTS[block][DEFAULT_VARIANTS[block]], place / "fmi3", fmi=3)
            for block in DEFAULT_VARIANTS]
    for fmu in [*built[1].values(), *fmi3]:
        assert fmu.stat().st_size <= MAX_FMU_BYTES, fmu
        with zipfile.ZipFile(fmu) as archive:
            names = set(archive.namelist())
            record = archive.read(f"resources/{runtime.RUNTIME_FOLDER}/RUNTIME.txt").decode()
            stdlib = zipfile.ZipFile(archive.open(f"resources/{runtime.RUNTIME_FOLDER}/{runtime.ZIP_NAME}"))
            modules = set(stdlib.namelist())
        assert f"resources/{runtime.RUNTIME_FOLDER}/LICENSE.txt" in names
        assert f"python = CPython {sys.version.split()[0]}" in record and "licence = PSF-2.0" in record
        assert "encodings/utf_8.pyc" in modules and "json/decoder.pyc" in modules  # pythonfmu's json
        assert not any(name.endswith(".py") for name in modules)
        assert "tkinter/__init__.pyc" not in modules and "unittest/__init__.pyc" not in modules  # only what runs


def test_the_build_is_byte_identical_from_process_to_process(tmp_path):
    """Each in a fresh process (the modules, the compiled files and the stripped libraries found anew)."""
    script = ("import sys; from cosim.catalog import VARIANTS, DEFAULT_VARIANTS; "
              "from cosim.fmu.build import build_fmu; recipe = VARIANTS['sensors'][DEFAULT_VARIANTS['sensors']]; "
              "[build_fmu(recipe, f'{sys.argv[1]}/fmi{f}', fmi=f) for f in (2, 3)]")
    digests = []
    for attempt in ("first", "second"):
        subprocess.run([sys.executable, "-c", script, str(tmp_path / attempt)], check=True, capture_output=True)
        digests.append(sorted((p.parent.name, p.read_bytes()) for p in (tmp_path / attempt).glob("*/*.fmu")))
    assert len(digests[0]) == 2 and digests[0] == digests[1]


def test_the_whole_vehicle_fmu_runs_in_the_sandbox(built, hosts, place):
    """Gen2Uuv.fmu (``build --system-fmu``) holds the five FMUs, each with its runtime: in the
    sandbox it gives what it gives on this machine (where the hosts' FMUs find this Python)."""
    out = place / "system_fmu"
    assert cli.main(["build", "--system-fmu", "--out", str(out)]) == 0
    fmu = out / "Gen2Uuv.fmu"
    command = [hosts["libcosim"], "fmu", fmu, STEP, STOP, "vehicle.depth"]
    sandboxed = values_printed(run_sandboxed(command, place).stdout)
    here = values_printed(run_clean(command, place))
    assert sandboxed["vehicle.depth"] == here["vehicle.depth"]
    assert abs(sandboxed["vehicle.depth"] - 0.4) < 1e-3  # the dive did happen
    done = run_sandboxed([hosts["ecos"], "simulate", "--path", fmu, "--stepSize", STEP, "--stopTime", 1.0,
                          "-l", "warn"], out, place)
    assert "uuv-cosim loader" not in done.stderr, done.stderr
