"""The lean FMUs (``uuv-cosim build --python system``) in hosts with no Python of their
own, in a clean environment: they use a Python on the machine (the one that built them,
or one the ``UUV_COSIM_*`` variables name). The FMUs that carry their own Python (the
default build) are tested in a sandbox with no Python at all in test_bundled_python.py.

Every host here is a C or C++ program (ecos's CLI, and small C hosts on
libcosim's and ecos's C APIs compiled from ``tests/hosts/`` with cc), started
with LD_PRELOAD, PYTHONPATH and PYTHONHOME removed: the FMUs must find their
Python themselves (``cosim/fmu/pythonfmu_loader.c``). The results are compared
with our master on the same stepping semantics.

The FMUs need a CPython 3 with its standard library and nothing else: they
also run on a Python whose numpy is hidden, and on Debian's CPython, which has
none.

libcosim steps exactly as our Jacobi master: the dive is equal to 1e-9 m (in
fact to the last bit), and so is ecos 0.7.2's, which hands the fins' initial
forces to the vehicle at initialization (checked below).
"""
import csv
import os
import shutil
import stat
import subprocess
import sys
import sysconfig
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

import cosim
from cosim.catalog import DEFAULT_VARIANTS, VARIANTS
from cosim.fmu import portable
from cosim.fmu.build import build_fmu
from cosim.scenario import definition as scenarios

HOSTS = Path(__file__).with_name("hosts")
STEP = 0.01
STOP = 30.0
BLOCK_OUTPUT = {"vehicle": "depth", "fins": "Z", "sensors": "depth", "controller": "Phi_bias_LF",
                "environment": "current_N"}


def site_packages(distribution):
    import importlib.util
    return Path(importlib.util.find_spec(distribution).origin).parent


def clean_environment(**extra):
    """The caller's environment without anything that would hand an FMU its Python."""
    environment = {k: v for k, v in os.environ.items()
                   if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")
                   and not k.startswith("UUV_COSIM_")}
    environment.update(extra)
    return environment


def run_clean(command, cwd, **extra):
    done = subprocess.run([str(c) for c in command], cwd=cwd, env=clean_environment(**extra),
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{command[0]} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}"
    return done.stdout


def compile_host(source, out_dir, library_dir=None, library=None):
    compiler = shutil.which(os.environ.get("CC", "cc"))
    assert compiler, "the tests need a C compiler (cc)"
    target = Path(out_dir) / source.replace(".c", "")
    command = [compiler, "-O1", "-Wall", "-o", str(target), str(HOSTS / source), "-ldl"]
    if library:
        command += [f"-L{library_dir}", f"-l:{library}", f"-Wl,-rpath,{library_dir}"]
    subprocess.run(command, check=True, capture_output=True, text=True)
    return target


def values_printed(stdout):
    return {line.split(" = ")[0]: float(line.split(" = ")[1]) for line in stdout.splitlines() if " = " in line}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(the .ssp, {block: .fmu}) of a fresh build."""
    out = tmp_path_factory.mktemp("portable_build")
    ssp = cosim.build(out, python="system")
    return ssp, {block: out / "fmus" / f"{VARIANTS[block][variant].identifier}.fmu"
                 for block, variant in DEFAULT_VARIANTS.items()}


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    out = tmp_path_factory.mktemp("hosts")
    libcosimc = site_packages("libcosimpy") / "libcosimc"
    ecos_binaries = site_packages("ecospy") / "binaries"
    # the wheel ships the CLI without its executable bit
    ecos = out / "ecos"
    shutil.copy2(ecos_binaries / "ecos", ecos)
    ecos.chmod(ecos.stat().st_mode | stat.S_IXUSR)
    return compile_hosts(out, libcosimc, ecos_binaries, ecos)


def compile_hosts(out, libcosimc, ecos_binaries, ecos):
    """{name: executable} of the C hosts, linked to the libraries in the folders given."""
    return {
        "libcosim": compile_host("libcosim_host.c", out, libcosimc, "libcosimc.so"),
        "ecos_c": compile_host("ecos_host.c", out, ecos_binaries, "libecosc.so"),
        "instantiate": compile_host("fmi2_instantiate.c", out),
        "fmi3": compile_host("fmi3_host.c", out),
        "instantiate_each": compile_host("fmi2_instantiate_each.c", out),
        "ecos": ecos,
    }


@pytest.fixture(scope="module")
def ours(built):
    ssp, _ = built
    return cosim.run("dive", stop_time=STOP, algorithm="jacobi", ssp=ssp).results


def test_loader_replaces_the_linux_binary(built):
    _, fmus = built
    for block, fmu in fmus.items():
        with zipfile.ZipFile(fmu) as archive:
            names = set(archive.namelist())
            identifier = fmu.stem
            assert f"binaries/linux64/{portable.REAL_BINARY}" in names
            assert f"binaries/win64/{identifier}.dll" in names  # pythonfmu's Windows binary, unchanged
            config = archive.read(portable.CONFIG_ENTRY).decode()
        assert f"libpython = {portable.shared_libpython()}" in config
        assert f"home = {sys.base_prefix}" in config
        # pythonfmu's Python side is bundled, the blocks need only the standard library: no pythonpath
        assert f"resources/{portable.PYTHONFMU_PACKAGES[2]}/__init__.py" in names
        assert "pythonpath =" not in config


def test_an_fmu_without_pythonfmus_python_side_records_where_it_is():
    entries = {"resources/slavemodule.txt": b"entry"}
    pythonfmu_folder = site_packages("pythonfmu").parent
    assert portable.pythonfmu_path(entries, 2) == str(pythonfmu_folder)
    assert f"pythonpath = {pythonfmu_folder}" in portable.runtime_config(portable.pythonfmu_path(entries, 2))


DIRECT_PATH_RUN = """
import sys
import cosim
from fmpy.fmi2 import fmi2LastSuccessfulTime
result = cosim.run("dive", ssp=sys.argv[1], stop_time=3.0, write_files=False)
open(sys.argv[2], "wb").write(result.results.tobytes())
execution = cosim.runner.runner.new_execution(cosim.system.ssd.load_system(sys.argv[1]),
                                              cosim.scenario.definition.load("dive"))
execution.instantiate()
execution.initialize()
execution.run(0.05, 0.01)
fmu = execution.slaves["vehicle"].fmu
print(fmu.getRealStatus(fmi2LastSuccessfulTime))
import gc, weakref
gc.disable()  # what reset drops is freed at once, not by a collection (no reference cycle)
old = weakref.ref(next(o for o in gc.get_objects() if type(o).__name__ == "UuvVehicle"))
fmu.reset()  # the direct calls go to the slave pythonfmu makes anew
print(fmu.getRealStatus(fmi2LastSuccessfulTime))
print(float(old() is None))
"""


def test_the_loaders_direct_calls_give_what_pythonfmus_give(built, tmp_path):
    """getReal, setReal and doStep straight to the block slaves (loader_fast.h) or through
    pythonfmu's C++ (UUV_COSIM_FAST_PATH=0): the same run to the bit, the time of the
    last completed step, and the slave a reset replaces freed with what the loader kept of it."""
    ssp, _ = built
    printed = {}
    for direct in ("1", "0"):
        done = subprocess.run([sys.executable, "-c", DIRECT_PATH_RUN, str(ssp), str(tmp_path / direct)],
                              capture_output=True, text=True, timeout=300,
                              env={**os.environ, "UUV_COSIM_FAST_PATH": direct})
        assert done.returncode == 0, done.stderr
        printed[direct] = [float(line) for line in done.stdout.split()]
    assert (tmp_path / "1").read_bytes() == (tmp_path / "0").read_bytes()
    assert printed["1"][0] == pytest.approx(0.05, abs=1e-12) and printed["1"][1] == 0.0
    assert printed["0"][0] == pytest.approx(0.05, abs=1e-12)
    assert printed["1"][2] == printed["0"][2] == 1.0


MANY_LISTS_RUN = """
import gc, sys
from cosim.runner.runner import new_execution
from cosim.scenario.definition import load
from cosim.system.ssd import load_system
execution = new_execution(load_system(sys.argv[1]), load("dive"))
execution.instantiate()
vehicle = execution.slaves["vehicle"]
parameters = [v for v in vehicle.model_description.modelVariables if v.causality == "parameter" and v.type == "Real"]
for variable in parameters:  # a list of its own each, as a master sets its start values
    vehicle.set_value(variable.name, float(variable.start))
execution.initialize()
execution.run(0.05, 0.01)
slave = next(o for o in gc.get_objects() if type(o).__name__ == "UuvVehicle")
through_set_real = []
library_set_real = slave.set_real
slave.set_real = lambda vrs, values: through_set_real.append(vrs) or library_set_real(vrs, values)
execution.start_time = execution.time
execution.run(execution.time + 0.05, 0.01)
print(len(parameters), len(through_set_real))
"""


def test_the_loader_moves_a_steps_lists_whole_after_many_other_lists(built):
    """A host that sets each of the vehicle's parameters in a list of its own before it steps
    (as our master does: more lists than the loader keeps movers for) still has every
    list of its steps moved whole by the slave's mover, never through set_real: the list
    used longest ago gives its place up (loader_fast.h)."""
    ssp, _ = built
    done = subprocess.run([sys.executable, "-c", MANY_LISTS_RUN, str(ssp)], capture_output=True, text=True,
                          timeout=300, env={**os.environ, "UUV_COSIM_FAST_PATH": "1"})
    assert done.returncode == 0, done.stderr
    parameters, through_set_real = map(int, done.stdout.split())
    assert parameters > 16 and through_set_real == 0


@pytest.mark.parametrize("preload", [False, True], ids=["clean", "LD_PRELOAD"])
def test_dive_in_the_libcosim_c_host_equals_our_jacobi_run(built, hosts, ours, tmp_path, preload):
    """Also with LD_PRELOAD=<libpython>, which libcosim's C API once refused (a garbage home)."""
    ssp, _ = built
    environment = {"LD_PRELOAD": portable.shared_libpython()} if preload else {}
    printed = values_printed(run_clean([hosts["libcosim"], "ssp", ssp, STEP, STOP, "vehicle.depth"], tmp_path,
                                       **environment))
    assert ours["time"][-1] == STOP
    assert abs(printed["vehicle.depth"] - ours["vehicle.depth"][-1]) <= 1e-9
    assert abs(printed["vehicle.depth"] - 0.4) < 1e-3  # the dive did happen


@pytest.mark.parametrize("block", sorted(BLOCK_OUTPUT))
def test_each_fmu_alone_in_the_libcosim_c_host(built, hosts, block, tmp_path):
    import fmpy

    _, fmus = built
    output = BLOCK_OUTPUT[block]
    printed = values_printed(run_clean([hosts["libcosim"], "fmu", fmus[block], STEP, 1.0, output], tmp_path))
    # the same FMU alone in fmpy (a Python host: the loader uses the host's interpreter)
    reference = fmpy.simulate_fmu(str(fmus[block]), stop_time=1.0, step_size=STEP, output=[output])
    assert printed[output] == pytest.approx(reference[output][-1], abs=1e-12)


def test_dive_in_ecos_c_api_equals_our_jacobi_run(built, hosts, ours, tmp_path):
    ssp, _ = built
    # ecos steps while t < stop with t accumulated as t + h: ask for half a step more to land on 30 s
    printed = values_printed(run_clean([hosts["ecos_c"], ssp, STEP, STOP + STEP / 2, "vehicle::depth"], tmp_path))
    assert printed["time"] == pytest.approx(STOP, abs=1e-9)
    assert abs(printed["vehicle::depth"] - ours["vehicle.depth"][-1]) <= 1e-9
    # the comparison resolves a one-step shift: against the step before, the two differ by its change
    assert abs(printed["vehicle::depth"] - ours["vehicle.depth"][-2]) > 1e-7


def read_ecos_csv(path):
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle, skipinitialspace=True))
    header = [name.split("[")[0].replace("::", ".") for name in rows[0]]
    return {name: np.array([float(row[i]) for row in rows[1:]]) for i, name in enumerate(header)}


@pytest.mark.parametrize("preload", [False, True], ids=["clean", "LD_PRELOAD"])
def test_dive_in_the_ecos_cli(built, hosts, ours, tmp_path, preload):
    """Also with LD_PRELOAD=<libpython> (pythonfmu's documented workaround, which ecos
    once answered with a segfault: the loader read an uninitialised home)."""
    ssp = tmp_path / built[0].name
    shutil.copy2(built[0], ssp)
    environment = {"LD_PRELOAD": portable.shared_libpython()} if preload else {}
    run_clean([hosts["ecos"], "simulate", "--path", ssp, "--stepSize", STEP, "--stopTime", STOP, "-l", "warn"],
              tmp_path, **environment)
    table = read_ecos_csv(ssp.with_suffix(".csv"))
    # rows at 0, h, ..., stop - h, six decimals; ecos at t is ours at t
    assert len(table["time"]) == int(round(STOP / STEP))
    np.testing.assert_allclose(table["vehicle.depth"], ours["vehicle.depth"][:-1], rtol=0, atol=5e-7)
    # after initialization the vehicle already has the fins' initial forces (the dive's saturated 45 deg bias)
    assert table["vehicle.fin_Z"][0] == table["fins.Z"][0] == pytest.approx(0.684, abs=1e-6)
    assert np.all(table["vehicle.current_N"] == 0.0)      # still water from the environment


@pytest.mark.parametrize("block", sorted(BLOCK_OUTPUT))
def test_each_fmu_in_the_ecos_cli(built, hosts, block, tmp_path):
    _, fmus = built
    fmu = tmp_path / fmus[block].name
    shutil.copy2(fmus[block], fmu)
    run_clean([hosts["ecos"], "simulate", "--path", fmu, "--stepSize", STEP, "--stopTime", 1.0, "-l", "warn"],
              tmp_path)
    table = read_ecos_csv(fmu.with_suffix(".csv"))
    assert len(table["time"]) == 100 and np.all(np.isfinite(table[f"instance.{BLOCK_OUTPUT[block]}"]))
    # ecos goes on, writing zeros, when an FMU fails to instantiate: the parameters it read
    # back must be the FMU's start values (six decimals, as ecos writes them)
    starts = {f"instance.{v.name}": float(v.start) for v in read_model_description(fmu).modelVariables
              if v.causality == "parameter" and v.type == "Real"}
    echoed = {name: table[name][0] for name in starts if name in table}
    assert any(abs(value) > 1e-3 for value in echoed.values())
    assert all(abs(echoed[name] - starts[name]) <= 5e-7 * max(1.0, abs(starts[name])) for name in echoed)


def test_a_missing_python_in_ecos_is_said_on_stderr(built, hosts, tmp_path):
    """ecos shows no FMI log message here and runs on with zeros: the loader says it on stderr too."""
    _, fmus = built
    fmu = tmp_path / fmus["fins"].name
    shutil.copy2(fmus["fins"], fmu)
    done = subprocess.run([str(hosts["ecos"]), "simulate", "--path", str(fmu), "--stepSize", str(STEP),
                           "--stopTime", "1.0"], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env=dict(clean_environment(), UUV_COSIM_LIBPYTHON="/nonexistent/libpython3.11.so"))
    assert "uuv-cosim loader: cannot load libpython '/nonexistent/libpython3.11.so'" in done.stderr


def unpack(fmu, folder):
    """(the unpacked folder, the model identifier, the GUID) of an FMI 2.0 FMU."""
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    return folder, fmu.stem, read_model_description(fmu).guid


@pytest.fixture(scope="module")
def unpacked_fins(built, tmp_path_factory):
    _, fmus = built
    return unpack(fmus["fins"], tmp_path_factory.mktemp("unpacked_fins"))


def instantiate(hosts, unpacked, *steps, **environment):
    """The C host's output: instantiate only, or with ``steps`` also run, free and unload."""
    folder, identifier, guid = unpacked
    return run_clean([hosts["instantiate"], folder, identifier, guid, *steps], folder, **environment)


def test_the_recorded_python_starts_in_a_c_host(hosts, unpacked_fins):
    assert "instance: created" in instantiate(hosts, unpacked_fins)


@pytest.mark.parametrize("environment, message", [
    ({"UUV_COSIM_LIBPYTHON": "/nonexistent/libpython3.11.so"},
     "cannot load libpython '/nonexistent/libpython3.11.so' (from UUV_COSIM_LIBPYTHON)"),
    ({"UUV_COSIM_PYTHONHOME": "/nonexistent"}, "Python home '/nonexistent' holds no standard library"),
    ({"UUV_COSIM_LIBPYTHON": "libc.so.6"}, "'libc.so.6' is not a libpython"),
])
def test_no_usable_python_is_a_logged_error_and_null(hosts, unpacked_fins, environment, message):
    printed = instantiate(hosts, unpacked_fins, **environment)
    assert "instance: NULL" in printed
    assert "status=3 category=logStatusError: uuv-cosim loader: " + message in printed


def test_a_partial_python_home_is_refused_before_python_starts(hosts, unpacked_fins, tmp_path):
    """A home holding only os.py once passed the loader's check, and CPython then ended the host."""
    series = sysconfig.get_python_version()
    (tmp_path / "lib" / f"python{series}").mkdir(parents=True)
    (tmp_path / "lib" / f"python{series}" / "os.py").touch()
    printed = instantiate(hosts, unpacked_fins, UUV_COSIM_PYTHONHOME=str(tmp_path))
    assert "instance: NULL" in printed
    assert (f"uuv-cosim loader: Python home '{tmp_path}' holds no standard library for "
            f"{portable.shared_libpython()} (Python {series}; "
            f"{tmp_path}/lib/python{series}/encodings/__init__.py is missing)") in printed


def broken_standard_library(home):
    """A home whose standard library has every landmark but a failing encodings package."""
    library = home / "lib" / f"python{sysconfig.get_python_version()}"
    (library / "encodings").mkdir(parents=True)
    (library / "lib-dynload").mkdir()
    (library / "os.py").touch()
    (library / "encodings" / "__init__.py").write_text("raise ImportError('a broken standard library')\n")
    return library


def test_a_broken_standard_library_is_a_logged_error_not_an_exit(hosts, unpacked_fins, tmp_path):
    """Every landmark there, but the encodings package fails: CPython's start reports it
    (Py_InitializeFromConfig's PyStatus) and the host goes on."""
    broken_standard_library(tmp_path)
    printed = instantiate(hosts, unpacked_fins, 1, UUV_COSIM_PYTHONHOME=str(tmp_path))
    assert "instance: NULL" in printed
    assert (f"uuv-cosim loader: the Python of '{portable.shared_libpython()}' did not start (home '{tmp_path}'"
            in printed)
    assert "init_fs_encoding: failed to get the Python codec of the filesystem encoding" in printed


def test_after_a_failed_start_the_next_fmu_does_not_start_python_again(built, hosts, tmp_path):
    """A start that failed past CPython's core leaves a half-made interpreter: the next
    FMU's loader refuses it with a message instead of building on it."""
    _, fmus = built
    library = broken_standard_library(tmp_path / "home")
    command = [hosts["instantiate_each"]]
    for block in ("fins", "sensors"):
        command += unpack(fmus[block], tmp_path / block)
    printed = run_clean(command, tmp_path, UUV_COSIM_PYTHONHOME=str(library.parent.parent))
    assert "UuvFins: NULL" in printed and "UuvSensors: NULL" in printed
    assert "init_fs_encoding" in printed
    assert "an earlier start of the Python of" in printed and "failed in this process" in printed


def test_a_preloaded_libpython_is_started_and_runs_the_fmu(hosts, unpacked_fins):
    """LD_PRELOAD=<libpython> (pythonfmu's documented workaround): a libpython in the
    process but not started. The loader starts that one, with the recorded home."""
    printed = instantiate(hosts, unpacked_fins, 100, LD_PRELOAD=portable.shared_libpython())
    assert "instance: created" in printed and "steps: 100, status: OK" in printed


def test_a_preloaded_libpython_is_checked_like_the_recorded_one(hosts, unpacked_fins):
    printed = instantiate(hosts, unpacked_fins, 1, LD_PRELOAD=portable.shared_libpython(),
                          UUV_COSIM_PYTHONHOME="/nonexistent")
    assert "instance: NULL" in printed and "Python home '/nonexistent' holds no standard library" in printed


DEBIAN_LIBPYTHON = Path("/usr/lib") / (sysconfig.get_config_var("MULTIARCH") or "") / "libpython3.11.so.1.0"


def fmu_alone_matches_fmpy(built, hosts, tmp_path, block, **environment):
    """Run one FMU for 1 s in the libcosim C host with ``environment``; its output against fmpy's."""
    import fmpy

    _, fmus = built
    output = BLOCK_OUTPUT[block]
    printed = values_printed(run_clean([hosts["libcosim"], "fmu", fmus[block], STEP, 1.0, output], tmp_path,
                                       **environment))
    reference = fmpy.simulate_fmu(str(fmus[block]), stop_time=1.0, step_size=STEP, output=[output])
    assert printed[output] == pytest.approx(reference[output][-1], abs=1e-12)


@pytest.mark.parametrize("block", ["vehicle", "controller"])
def test_the_fmus_run_on_the_recorded_python_with_numpy_hidden(built, hosts, tmp_path, block):
    """numpy that cannot be imported, first on the FMU's pythonpath: the FMU runs all the same."""
    hidden = tmp_path / "hidden"
    (hidden / "numpy").mkdir(parents=True)
    (hidden / "numpy" / "__init__.py").write_text("raise ImportError('numpy is hidden from this FMU')\n")
    fmu_alone_matches_fmpy(built, hosts, tmp_path, block, UUV_COSIM_PYTHONPATH=str(hidden))


@pytest.mark.parametrize("block", ["vehicle", "fins"])
def test_the_fmus_run_on_a_python_that_has_no_numpy(built, hosts, tmp_path, block):
    """Debian's CPython 3.11 (apt libpython3.11), which has only its standard library and
    Debian's few packages, no numpy, and is not the Python that built the FMUs."""
    assert DEBIAN_LIBPYTHON.is_file(), "the test needs Debian's libpython3.11 (apt-get install libpython3.11)"
    assert subprocess.run(["/usr/bin/python3.11", "-c", "import numpy"], capture_output=True).returncode != 0, \
        "the test needs a Debian Python without numpy (python3-numpy is installed)"
    # an embedded CPython looks for "python3" on PATH and takes in the venv it finds there: keep ours off it
    fmu_alone_matches_fmpy(built, hosts, tmp_path, block, UUV_COSIM_LIBPYTHON=str(DEBIAN_LIBPYTHON),
                           UUV_COSIM_PYTHONHOME="/usr", PATH="/usr/bin:/bin")


def test_an_fmu_whose_own_module_does_not_import_is_a_logged_error_and_null(built, hosts, tmp_path):
    """The loader imports the FMU's entry module itself, so what is missing is said, by name."""
    folder, identifier, guid = unpack(built[1]["fins"], tmp_path / "fins")
    (folder / "resources" / "uuv_cosim_fins" / "fins" / "model.py").unlink()
    printed = instantiate(hosts, (folder, identifier, guid))
    assert "instance: NULL" in printed
    assert (f"cannot import the FMU's module uuv_cosim_fins_entry from {folder.resolve()}/resources "
            "(No module named 'uuv_cosim_fins.fins.model'") in printed


def test_a_statically_linked_python_host_uses_its_own_interpreter(built, tmp_path):
    """Debian's /usr/bin/python3 has libpython linked in: the loader must not load a second one."""
    run_in_the_static_python_host(built[1]["vehicle"], tmp_path)


def run_in_the_static_python_host(fmu, folder):
    """One second of the vehicle ``fmu`` in fmpy on Debian's /usr/bin/python3 (libpython
    linked in): no libpython mapped beside it, and the depth fmpy gives here."""
    import fmpy

    host = Path("/usr/bin/python3")
    assert host.is_file(), "the test needs Debian's /usr/bin/python3"
    if "libpython" in subprocess.run(["ldd", str(host)], capture_output=True, text=True).stdout:
        pytest.skip(f"{host} links a shared libpython")
    # fmpy and numpy (which fmpy needs) come from this venv's site-packages (Debian's python3 has neither)
    done = subprocess.run([str(host), str(HOSTS / "static_python_dive.py"), str(fmu)],
                          cwd=folder, capture_output=True, text=True,
                          env=clean_environment(PYTHONPATH=str(site_packages("fmpy").parent)))
    assert done.returncode == 0, done.stderr
    assert "libpython mapped: False" in done.stdout
    reference = fmpy.simulate_fmu(str(fmu), stop_time=1.0, step_size=0.01,
                                  start_values={"fin_Z": 0.684}, output=["depth"])
    assert float(done.stdout.split("depth = ")[1].split()[0]) == float(reference["depth"][-1]) > 0.005


def test_without_a_compiler_the_build_warns_and_keeps_pythonfmus_binary(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fmu = build_fmu(VARIANTS["fins"][DEFAULT_VARIANTS["fins"]], tmp_path)
    assert any(issubclass(w.category, portable.PortabilityWarning) and "LD_PRELOAD" in str(w.message)
               for w in caught)
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
    assert f"binaries/linux64/{fmu.stem}.so" in names and portable.CONFIG_ENTRY not in names


def under_valgrind(host_command, cwd, **environment):
    """(exit status, output, valgrind's report) of a C host run under valgrind."""
    valgrind = shutil.which("valgrind")
    assert valgrind, "the test needs valgrind (apt-get install valgrind; .ci/run installs it)"
    done = subprocess.run([valgrind, "--error-exitcode=99", *[str(c) for c in host_command]],
                          cwd=cwd, env=clean_environment(**environment), capture_output=True, text=True, timeout=900)
    return done.returncode, done.stdout, done.stderr


def run_under_valgrind(hosts, unpacked, steps, **environment):
    """The FMI 2.0 C host loading, running ``steps`` steps, freeing and unloading an FMU."""
    folder, identifier, guid = unpacked
    return under_valgrind([hosts["instantiate"], folder, identifier, guid, steps], folder, **environment)


@pytest.mark.parametrize("block", sorted(BLOCK_OUTPUT))
def test_each_fmu_in_a_c_host_under_valgrind(built, hosts, block, tmp_path):
    """No invalid read or write, no jump on an uninitialised value, in the loader, in
    pythonfmu's binary, in the interpreter or in the dynamic linker, from dlopen to exit,
    with nothing suppressed."""
    _, fmus = built
    status, printed, report = run_under_valgrind(hosts, unpack(fmus[block], tmp_path), 10)
    assert "instance: created" in printed and "steps: 10, status: OK" in printed, report
    assert status == 0 and "ERROR SUMMARY: 0 errors from 0 contexts (suppressed: 0" in report, report


def test_an_fmi3_fmu_in_a_c_host_under_valgrind(hosts, tmp_path):
    """The FMI 3.0 loader (the same source, -DUUV_COSIM_FMI3) and pythonfmu3's binary, on the vehicle."""
    fmu = build_fmu(VARIANTS["vehicle"][DEFAULT_VARIANTS["vehicle"]], tmp_path / "fmu", fmi=3)
    description = read_model_description(fmu)
    depth = next(v.valueReference for v in description.modelVariables if v.name == "depth")
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    status, printed, report = under_valgrind(
        [hosts["fmi3"], folder, fmu.stem, description.instantiationToken, 0.0, STEP, 10 * STEP, depth], folder)
    assert "instance: created" in printed and "status = 0" in printed, report
    assert status == 0 and "ERROR SUMMARY: 0 errors from 0 contexts (suppressed: 0" in report, report


def test_a_preloaded_libpython_under_valgrind(hosts, unpacked_fins):
    """With LD_PRELOAD the loader once read an uninitialised struct (garbage as the home)."""
    status, printed, report = run_under_valgrind(hosts, unpacked_fins, 10, LD_PRELOAD=portable.shared_libpython())
    assert "steps: 10, status: OK" in printed, report
    assert status == 0 and "ERROR SUMMARY: 0 errors from 0 contexts (suppressed: 0" in report, report


def test_the_fmus_declare_the_experiment_they_are_validated_at(built, tmp_path):
    """FMI 2.0 and 3.0: the dive's communication step and stop time, so a host needs no flags."""
    dive = scenarios.load("dive")
    _, fmus = built
    fmi3 = build_fmu(VARIANTS["fins"][DEFAULT_VARIANTS["fins"]], tmp_path, fmi=3)
    for fmu in [*fmus.values(), fmi3]:
        experiment = read_model_description(fmu).defaultExperiment
        assert experiment is not None, fmu
        assert (float(experiment.startTime), float(experiment.stopTime), float(experiment.stepSize)) == \
            (0.0, dive.stop_time, dive.step_size), fmu
        assert experiment.tolerance is None  # co-simulation: the blocks take no tolerance


def test_a_host_that_reads_the_default_experiment_needs_no_step_or_stop(built):
    """fmpy takes the stop time it is not given from the DefaultExperiment and steps
    (by its output interval, about stop / 500) in whole multiples of its step size.
    ecos 0.7.2's CLI requires --stepSize whatever the FMU declares."""
    import fmpy

    _, fmus = built
    experiment = read_model_description(fmus["fins"]).defaultExperiment
    step, stop = float(experiment.stepSize), float(experiment.stopTime)
    time = fmpy.simulate_fmu(str(fmus["fins"]), output=["Z"])["time"]
    steps_per_interval = np.diff(time) / step
    np.testing.assert_allclose(steps_per_interval, np.round(steps_per_interval), rtol=0, atol=1e-6)
    assert time[-1] == pytest.approx(stop, abs=1e-9)
