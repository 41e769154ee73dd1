"""Start-up: ``import cosim`` and the CLI's help and version load none of the heavy third-party
packages (each is imported by the function that needs it), and the public API's names load
on first use (cosim/__init__.py, PEP 562). A fresh interpreter each time: this test session
has imported them all long ago."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import cosim

ROOT = Path(__file__).resolve().parent.parent
# the third-party packages that a command needs only when it runs (numpy alone takes a tenth of a second)
HEAVY = ("numpy", "scipy", "matplotlib", "pint", "fmpy", "dask", "distributed", "tqdm", "lxml",
         "fmu_manipulation_toolbox", "pythonfmu", "pythonfmu3")
REPORT = f"import json, sys; print(json.dumps(sorted({{m.partition('.')[0] for m in sys.modules}} & {set(HEAVY)!r})))"


def python(*args):
    """A fresh interpreter on this tree's sources."""
    done = subprocess.run([sys.executable, *args], env={**os.environ, "PYTHONPATH": str(ROOT)},
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return done.stdout


def heavy_modules_after(code):
    """The heavy packages loaded once ``code`` ran in a fresh interpreter (a SystemExit of
    argparse's --help counts as having run)."""
    script = f"try:\n    {code}\nexcept SystemExit:\n    pass\n{REPORT}"
    return json.loads(python("-c", script).strip().splitlines()[-1])


def test_the_check_sees_a_heavy_import():
    assert heavy_modules_after("import numpy") == ["numpy"]


@pytest.mark.parametrize("code", [
    "import cosim",
    "import cosim.cli.main",
    "from cosim.cli.main import main; main(['--help'])",
    "from cosim.cli.main import main; main(['--version'])",
    "from cosim.cli.main import main; main(['run', '--help'])",
    "from cosim.cli.main import main; main(['sweep', '--help'])",
])
def test_start_up_imports_no_heavy_package(code):
    assert heavy_modules_after(code) == []


def test_the_console_script_prints_its_help():
    shown = python("-m", "cosim.cli.main", "--help")
    assert "usage: uuv-cosim" in shown and all(command in shown for command in ("run", "sweep", "build", "paper"))


def test_the_public_api_loads_on_first_use():
    from cosim.runner.runner import run
    from cosim.study.sweep import sweep

    assert cosim.run is run and cosim.sweep is sweep
    assert {"run", "build", "sweep", "RunResult", "SweepResult"} <= set(dir(cosim))
    with pytest.raises(AttributeError, match="module 'cosim' has no attribute 'rnu'"):
        cosim.rnu  # noqa: B018


def test_importing_cosim_alone_leaves_the_co_simulation_layer_unloaded():
    script = "import json, sys, cosim; print(json.dumps(sorted(m for m in sys.modules if m.startswith('cosim'))))"
    assert json.loads(python("-c", script)) == ["cosim", "cosim.errors"]


def test_the_help_loads_no_command_module():
    """`uuv-cosim --help` needs only the commands' help lines: no command's module (between them
    they import most of cosim) is loaded; `run --help` loads run's alone of them."""
    def command_modules_after(argv):
        script = (f"import json, sys\nfrom cosim.cli.main import COMMANDS, main\ntry:\n    main({argv!r})\n"
                  "except SystemExit:\n    pass\n"
                  "loaded = [name for name, _ in COMMANDS.values() if f'cosim.cli.{name}' in sys.modules]\n"
                  "print(json.dumps(sorted(loaded)))")
        return json.loads(python("-c", script).strip().splitlines()[-1])

    assert command_modules_after(["--help"]) == []
    assert command_modules_after(["run", "--help"]) == ["run"]
    assert command_modules_after(["--version"]) == []


def test_a_run_of_the_dive_loads_no_unit_registry(built_ssp, tmp_path):
    """pint's import and registry cost a process most of a second: the dive's description
    shows its values in cm and deg/cm, units made of the blocks' own, which need none."""
    code = (f"from cosim.cli.main import main; main(['run', 'dive', '--ssp', {str(built_ssp)!r}, "
            f"'--stop-time', '0.1', '--out', {str(tmp_path / 'out')!r}])")
    assert "pint" not in heavy_modules_after(code)
    assert "z_com = 40 cm" in (tmp_path / "out" / "dive_summary.txt").read_text()
