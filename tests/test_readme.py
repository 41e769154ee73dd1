"""The README's commands as a user types them: the quick start's run, the Python example,
every concrete `uuv-cosim show` and `list`, and the other tools' examples, each run from a
fresh folder with the console script, so the README cannot drift from the code."""
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
BIN = Path(sys.executable).parent


def section(title):
    """The text of the README section whose heading is ``title``, up to the next heading of any level."""
    start = README.index(f"\n{title}\n")
    following = re.search(r"\n#{2,3} ", README[start + len(title) + 2:])
    return README[start:start + len(title) + 2 + (following.start() if following else len(README))]


def blocks(text, language):
    return re.findall(rf"```{language}\n(.*?)```", text, re.S)


def command_lines(text):
    """The commands of the ``sh`` blocks of ``text``, comments taken off."""
    return [line.split("  #")[0].strip() for block in blocks(text, "sh") for line in block.splitlines()
            if line.strip() and not line.startswith(" ")]


def run(command, cwd, timeout=300):
    """A command line as a shell runs it, in ``cwd``, with this tree and its venv first on the paths."""
    environment = dict(os.environ, PYTHONPATH=str(ROOT), PATH=f"{BIN}{os.pathsep}{os.environ['PATH']}")
    return subprocess.run(command, shell=True, cwd=cwd, env=environment, capture_output=True, text=True,
                          timeout=timeout)


def test_the_quick_start_runs_as_typed_and_prints_what_it_says(tmp_path):
    quick = section("## Quick start")
    install_and_run, tests = command_lines(quick)[:2]  # two commands: the main job, then the tests
    # a fresh Debian or Ubuntu: a venv first (its pip refuses a system install)
    assert install_and_run.startswith('python3 -m venv .venv && . .venv/bin/activate && pip install ".[test]" && ')
    first_run = install_and_run.split("&&")[-1].strip()
    assert first_run == "uuv-cosim run dive"
    assert tests == "python -m pytest -q"
    assert "only `pip install .`" in quick  # the light install a run alone needs
    done = run(first_run, tmp_path)
    assert done.returncode == 0, done.stderr
    for printed in re.findall(r"\n    (\S.*)", quick.split("prints for example")[1].split("\n\n\n")[0]):
        assert printed in done.stdout
    for name in ("dive.csv", "dive.png", "dive_summary.txt", "dive_manifest.json"):
        assert (tmp_path / "out" / name).is_file()
    assert 'pip install -e ".[test]"' in quick  # working on the sources


def test_the_python_example_runs(tmp_path):
    example = blocks(section("## Commands"), "python")[0]
    done = run(f"{shlex.quote(sys.executable)} -c {shlex.quote(example)}", tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "turn_damped.csv").is_file()


def _show_and_list_lines():
    inline = re.findall(r"`(uuv-cosim (?:show|list)[^`]*)`", README)
    typed = [line for line in command_lines(README) if re.match(r"uuv-cosim (show|list)\b", line)]
    # the synopsis lines (BLOCK|SCENARIO, FILE.fmu) are forms, not commands
    return sorted({line for line in inline + typed if not re.search(r"[A-Z]{3,}|\|", line)})


@pytest.mark.parametrize("command", _show_and_list_lines())
def test_every_show_and_list_line_runs(command, tmp_path):
    done = run(command, tmp_path, timeout=120)
    assert done.returncode == 0 and done.stdout, f"{command}: {done.stderr}"


def test_the_show_and_list_lines_cover_a_sweep():
    assert "uuv-cosim show dive_gains" in _show_and_list_lines() and "uuv-cosim list" in _show_and_list_lines()


def test_the_other_tools_examples_run_and_agree(tmp_path):
    tools = section("## Using the FMUs and the .ssp in other tools")
    assert 'pip install ".[interop]"' in command_lines(tools)[0]
    build = command_lines(tools)[1]
    assert build == "uuv-cosim build" and run(build, tmp_path).returncode == 0
    ran = 0
    for example in blocks(tools, "python"):
        if "libcosimpy" in example and run(f"{shlex.quote(sys.executable)} -c 'import libcosimpy'",
                                           tmp_path).returncode:
            continue  # the interop extra is not installed here
        done = run(f"{shlex.quote(sys.executable)} -c {shlex.quote(example)}", tmp_path)
        assert done.returncode == 0, done.stderr
        depth = float(re.search(r"depth at 30 s ([0-9.e+-]+) m", done.stdout).group(1))
        assert depth == pytest.approx(0.4002, abs=2e-4)  # 40 cm, settled (our Jacobi run: 0.400187 m)
        ran += 1
    assert ran >= 1


def test_the_fmi3_c_host_runs_as_printed(tmp_path):
    hosts = section("## FMI 3.0").split("**Hosts.**")[1]
    commands = [line for line in command_lines(hosts) if not line.startswith("$ECOS")]  # ecos: test_fmi3.py
    (tmp_path / "tests").symlink_to(ROOT / "tests")  # the commands name the clone's tests/hosts
    done = run(" && ".join(commands), tmp_path)
    assert done.returncode == 0, done.stderr
    printed = re.search(r"`(value = [0-9.]+)` m", hosts).group(1)
    assert "status = 0" in done.stdout and printed in done.stdout
