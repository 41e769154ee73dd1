"""`uuv-cosim run` draws its figure in a child process started with the run (matplotlib's
import overlaps the simulation): the PNG is the one the run's own process draws, and a child
that is gone or fails leaves the figure to the run's process."""
import json
import os
import subprocess
import sys
from pathlib import Path

import cosim
from cosim.runner import figure_process, plots

ROOT = Path(__file__).resolve().parent.parent


def test_the_child_draws_the_same_png_and_the_run_imports_no_matplotlib(built_ssp, tmp_path):
    script = f"""
import json, os, sys
from cosim.cli.main import main
from cosim.runner import figure_process
arguments = ['run', 'dive', '--ssp', {str(built_ssp)!r}, '--stop-time', '3']
main(arguments + ['--out', {str(tmp_path / 'child')!r}])
drawn_aside = 'matplotlib' not in sys.modules
figure_process.os.cpu_count = lambda: 1  # one core: no child, the run's process draws
main(arguments + ['--out', {str(tmp_path / 'here')!r}])
print(json.dumps([drawn_aside, 'matplotlib' in sys.modules]))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [True, True]
    child, here = (tmp_path / "child" / "dive.png").read_bytes(), (tmp_path / "here" / "dive.png").read_bytes()
    assert child[:8] == b"\x89PNG\r\n\x1a\n" and child == here


def test_a_child_that_fails_leaves_the_figure_to_this_process(built_ssp, tmp_path, monkeypatch):
    result = cosim.run("dive", ssp=built_ssp, stop_time=2.0)
    failing = [sys.executable, "-c", "import sys; sys.stdin.buffer.read(); sys.exit(3)"]
    monkeypatch.setattr(figure_process, "_start", lambda prepare: subprocess.Popen(
        failing, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    monkeypatch.setattr(figure_process.os, "cpu_count", lambda: 2)
    with figure_process.drawn_aside(plots.prepare):
        child = figure_process._child
        plots.plot(result, tmp_path / "fallback.png")
    assert child.returncode == 3
    plots.write_png(tmp_path / "direct.png", result)
    assert (tmp_path / "fallback.png").read_bytes() == (tmp_path / "direct.png").read_bytes()


def test_a_child_given_no_figure_is_ended(monkeypatch):
    monkeypatch.setattr(figure_process.os, "cpu_count", lambda: 2)
    with figure_process.drawn_aside(plots.prepare):
        child = figure_process._child
        assert child is not None and child.poll() is None
    assert child.returncode is not None and figure_process._child is None


def test_a_data_file_that_cannot_be_written_ends_the_child_and_leaves_no_part_file(built_ssp, tmp_path, monkeypatch):
    import errno

    from cosim.runner import outputs
    result = cosim.run("dive", ssp=built_ssp, stop_time=2.0)
    calls = []

    def full_disk(result, path):
        calls.append(path)
        if len(calls) == 1:  # the output folder's; the fallback folder takes the files
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return outputs.write_csv.__wrapped__(result, path)

    full_disk.__wrapped__ = outputs.write_csv
    monkeypatch.setattr(outputs, "write_csv", full_disk)
    monkeypatch.setattr(figure_process.os, "cpu_count", lambda: 2)
    with figure_process.drawn_aside(plots.prepare):
        child = figure_process._child
        files = outputs.write_outputs(result, tmp_path / "out")
    assert child.poll() is not None
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == []
    assert files["png"].parent != tmp_path / "out" and files["png"].read_bytes()[:4] == b"\x89PNG"
    assert "No space left on device" in result.write_error


def test_a_sweep_draws_its_plots_in_the_child_the_same_as_in_its_own_process(tmp_path):
    spec = tmp_path / "grid.toml"
    short_dive = ROOT / "tests" / "data" / "short_dive.toml"
    spec.write_text(f'scenario = {str(short_dive)!r}\nmetrics = ["depth at 1.5-2 s"]\n\n'
                    '[grid]\n"controller.K_z" = [150.0, 300.0]\n', encoding="utf-8")
    script = f"""
import json, sys
from cosim.cli.main import main
from cosim.runner import figure_process
arguments = ['sweep', {str(spec)!r}, '--workers', '1', '--out']
main(arguments + [{str(tmp_path / 'child')!r}])
drawn_aside = 'matplotlib' not in sys.modules
figure_process.os.cpu_count = lambda: 1  # one core: no child, the sweep's process draws
main(arguments + [{str(tmp_path / 'here')!r}])
print(json.dumps([drawn_aside, 'matplotlib' in sys.modules]))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [True, True]
    name = "sweep_depth_at_1_5_2_s.png"
    child, here = (tmp_path / "child" / name).read_bytes(), (tmp_path / "here" / name).read_bytes()
    assert child[:8] == b"\x89PNG\r\n\x1a\n" and child == here
