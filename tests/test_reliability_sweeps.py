"""Sweeps in a hostile environment, with real processes: a user's script calling
cosim.sweep at its top level, the sweep's process killed (SIGKILL) or stopped
(SIGTERM, SIGHUP) while its workers run, and --resume finishing it."""
import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import psutil
import pytest

ROOT = Path(__file__).resolve().parents[1]
SHORT_DIVE = str(Path(__file__).with_name("data") / "short_dive.toml")
RUNS = 6
# runs long enough (a few tenths of a second each) that a signal sent after the first row
# finds the sweep running
SPEC = textwrap.dedent(f"""\
    scenario = "dive"
    stop_time = 20.0
    metrics = ["dive: overshoot"]
    [grid]
    "controller.K_z" = {[150.0 + 50.0 * i for i in range(RUNS)]}
    """)


def environment(tmpdir=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    if tmpdir is not None:
        env["TMPDIR"] = str(tmpdir)
    return env


def console_script():
    return [sys.executable, "-c", "import sys; from cosim.cli.main import main; sys.exit(main())"]


def rows(csv_path):
    with open(csv_path, newline="", encoding="utf-8") as file:
        return list(csv.DictReader(file))


def wait_for_rows(csv_path, count, process, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()
        try:
            if len(rows(csv_path)) >= count:
                return
        except (OSError, csv.Error):
            pass
        time.sleep(0.05)
    raise AssertionError(f"no {count} row(s) in {csv_path} after {timeout} s")


def processes_of_session(session):
    found = []
    for process in psutil.process_iter():
        try:
            if os.getsid(process.pid) == session and process.status() != psutil.STATUS_ZOMBIE:
                found.append(process)
        except (psutil.Error, ProcessLookupError, PermissionError):
            pass
    return found


def wait_until_none_left(session, timeout=20.0):
    """The processes of the sweep's session still alive after timeout (they should end at once)."""
    deadline = time.monotonic() + timeout
    while (left := processes_of_session(session)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return [" ".join(process.cmdline())[:120] for process in left]


@pytest.fixture
def sweep_spec(tmp_path):
    path = tmp_path / "gains.toml"
    path.write_text(SPEC, encoding="utf-8")
    return path


def start_sweep(spec, out, tmpdir, workers=2, ignore_ctrl_c=False):
    """uuv-cosim sweep in its own session (so that what it leaves behind can be found),
    its output on pipes as `out=$(uuv-cosim sweep ...)` has them, its temporary
    folders in ``tmpdir``; with Ctrl-C ignored as a script's background job has it."""
    def ignoring_ctrl_c():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    return subprocess.Popen(console_script() + ["sweep", str(spec), "--workers", str(workers), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=environment(tmpdir),
                            start_new_session=True, cwd=spec.parent,
                            preexec_fn=ignoring_ctrl_c if ignore_ctrl_c else None)


@pytest.mark.parametrize("number, workers, ignore_ctrl_c", [
    (signal.SIGKILL, 2, False), (signal.SIGTERM, 2, False), (signal.SIGHUP, 2, False),
    (signal.SIGTERM, 2, True),    # a background job of a script: SIGINT ignored, SIGTERM still stops it
    (signal.SIGHUP, 1, False),    # in the sweep's own process: the run stops at its next step
])
def test_a_stopped_sweep_leaves_no_process_keeps_its_rows_and_resumes(number, workers, ignore_ctrl_c, sweep_spec,
                                                                       tmp_path):
    out, tmpdir = tmp_path / "out", tmp_path / "tmp"
    tmpdir.mkdir()
    sweep = start_sweep(sweep_spec, out, tmpdir, workers, ignore_ctrl_c)
    wait_for_rows(out / "sweep.csv", 1, sweep)
    if workers > 1:
        assert len(psutil.Process(sweep.pid).children(recursive=True)) >= 2  # the workers run
    os.kill(sweep.pid, number)
    _, stderr = sweep.communicate(timeout=30)   # every holder of the pipes is gone
    assert wait_until_none_left(sweep.pid) == []
    kept = rows(out / "sweep.csv")
    assert 1 <= len(kept) < RUNS and all(row["status"] == "ok" for row in kept)
    if number == signal.SIGKILL:
        assert sweep.returncode == -signal.SIGKILL
    else:
        assert sweep.returncode == 128 + number
        assert f"by {signal.Signals(number).name}; the finished rows are in" in stderr.decode()
        assert "Traceback" not in stderr.decode()
        if workers > 1:   # (in the sweep's own process the FMUs fmpy unpacks are the run's to remove)
            assert list(tmpdir.iterdir()) == []   # the workers' unpacked systems and FMUs too

    resumed = subprocess.run(console_script() + ["sweep", str(sweep_spec), "--workers", "2", "--out", str(out),
                                                 "--resume"], capture_output=True, text=True, env=environment())
    assert resumed.returncode == 0, resumed.stderr
    finished = rows(out / "sweep.csv")
    assert [int(row["run_id"]) for row in finished] == list(range(RUNS))
    assert {row["run_id"]: row for row in finished}.items() >= {row["run_id"]: row for row in kept}.items()


def readme_sweep_example(spec):
    """The README's Python sweep example, the built-in spec it names swapped for ``spec``
    (a few short dives, so that the test takes seconds), and a line that prints the rows."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Sweeps and Monte Carlo studies"):]
    block = section[section.index("```python\n") + len("```python\n"):]
    block = block[:block.index("```")]
    assert 'cosim.sweep("dive_gains", workers=2, out_dir="study")' in block
    return block.replace('"dive_gains"', repr(str(spec))) + \
        'print("rows", len(table.rows), sorted(row["status"] for row in table.rows))\n'


@pytest.mark.parametrize("how", ["file", "stdin"])
def test_the_readme_sweep_runs_at_a_scripts_top_level(how, tmp_path):
    """The README's example as a user types it: no `if __name__ == "__main__":` guard,
    in a script file and piped to python (the workers must not run the script again)."""
    spec = tmp_path / "short_gains.toml"
    spec.write_text(textwrap.dedent("""\
        scenario = "dive"
        stop_time = 2.0
        metrics = ["dive: time to 90 % of z_com", "dive: overshoot"]
        [grid]
        "controller.K_z" = [150.0, 300.0, 450.0]
        """), encoding="utf-8")
    source = readme_sweep_example(spec)
    script = tmp_path / "study.py"
    script.write_text(source, encoding="utf-8")
    command = [sys.executable, str(script)] if how == "file" else [sys.executable, "-"]
    done = subprocess.run(command, capture_output=True, text=True, env=environment(), cwd=tmp_path, timeout=300,
                          input=source if how == "stdin" else None)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("rows 3 ['ok', 'ok', 'ok']") == 1   # printed once: the script ran once
    assert [int(row["run_id"]) for row in rows(tmp_path / "study" / "sweep.csv")] == [0, 1, 2]


# -- a full disk ------------------------------------------------------------------------------------
@pytest.fixture
def small_disk(tmp_path):
    """A real 64 KiB file system (tmpfs; needs root, as in CI)."""
    mount_point = tmp_path / "small"
    mount_point.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount_point)],
                                           capture_output=True).returncode != 0:
        pytest.skip("mounting a small tmpfs needs root")
    yield mount_point
    subprocess.run(["umount", str(mount_point)], check=True)


TRACES = ["vehicle.depth", "vehicle.theta", "vehicle.w", "vehicle.q", "vehicle.x"]


def test_a_full_disk_while_writing_traces_is_one_line_and_keeps_whole_rows(small_disk, tmp_path, capsys):
    from cosim.cli import main as cli
    spec = tmp_path / "traces.toml"
    spec.write_text(textwrap.dedent(f"""\
        scenario = {SHORT_DIVE!r}
        metrics = ["depth at 1.5-2 s"]
        traces = {TRACES}
        [grid]
        "controller.K_z" = [150.0, 200.0, 250.0, 300.0, 350.0, 400.0, 450.0, 500.0]
        """), encoding="utf-8")
    out = small_disk / "study"
    status = cli.main(["sweep", str(spec), "--workers", "1", "--out", str(out)])
    stderr = capsys.readouterr().err
    assert status == 1
    lines = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and "Traceback" not in stderr
    assert "/traces/run_" in lines[0] and "No space left on device" in lines[0] and "--resume" in lines[0]
    kept = rows(out / "sweep.csv")
    assert 1 <= len(kept) < 8
    assert [int(row["run_id"]) for row in kept] == list(range(len(kept)))  # whole rows, none lost
    traces = sorted(p.name for p in (out / "traces").iterdir())
    assert traces == [f"run_{i:04d}.csv" for i in range(len(kept))]   # no torn or partial trace left
    for name in traces:
        assert len(rows(out / "traces" / name)) == 201    # every trace whole: 0 to 2 s in 0.01 s


def test_a_row_that_does_not_fit_on_the_disk_is_cut_back_to_whole_rows(small_disk):
    from cosim.study.files import RowAppender
    path = small_disk / "sweep.csv"
    appender = RowAppender(path, header="run_id,value\n")
    line = "7," + "9" * 997 + "\n"      # 1000 bytes: the disk fills part-way through one of them
    with pytest.raises(OSError) as full:
        for _ in range(1000):
            appender.append(line)
    appender.close()
    assert full.value.filename == str(path) and "No space left on device" in str(full.value)
    text = path.read_text(encoding="utf-8")
    body = text[len("run_id,value\n"):]
    assert text.startswith("run_id,value\n") and body and len(body) % len(line) == 0
    assert set(body.splitlines()) == {line.rstrip()}


# -- --resume against the spec ----------------------------------------------------------------------
@pytest.fixture
def finished_sweep(tmp_path):
    import cosim
    spec = {"scenario": SHORT_DIVE, "metrics": ["depth at 1.5-2 s"], "grid": {"controller.K_z": [150.0, 300.0]}}
    out = tmp_path / "study"
    cosim.sweep(spec, workers=1, out_dir=out)
    return spec, out


@pytest.mark.parametrize("edit, message", [
    (lambda lines: lines[:2] + ["x" + lines[2][1:]], "line 3: run_id 'x' is not a run of this spec (0 to 1)"),
    (lambda lines: lines + [lines[1]], "lines 2 and 4: run_id 0 twice"),
    (lambda lines: lines + ["7" + lines[1][1:]], "line 4: run_id '7' is not a run of this spec"),
    (lambda lines: lines + [lines[1][:12]], "line 4: not a whole row"),
])
def test_resume_refuses_run_ids_the_spec_does_not_have(finished_sweep, edit, message):
    import cosim
    spec, out = finished_sweep
    csv_path = out / "sweep.csv"
    csv_path.write_text("\n".join(edit(csv_path.read_text(encoding="utf-8").splitlines())) + "\n", encoding="utf-8")
    with pytest.raises(cosim.SweepError) as refused:
        cosim.sweep(spec, workers=1, out_dir=out, resume=True)
    assert message in str(refused.value) and str(csv_path) in str(refused.value)


# -- a Dask cluster that goes away ------------------------------------------------------------------
def dask_process(*arguments, session=True):
    return subprocess.Popen([sys.executable, "-m", *arguments], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=environment(), start_new_session=session)


@pytest.fixture
def dask_cluster(tmp_path):
    """A real scheduler process and two worker processes (distributed's command lines):
    (address, scheduler, [workers])."""
    pytest.importorskip("distributed", reason="installed with the test extra")
    address_file = tmp_path / "scheduler.json"
    scheduler = dask_process("distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                             "--no-dashboard", "--scheduler-file", str(address_file))
    workers = []
    try:
        deadline = time.monotonic() + 60
        while not address_file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        address = json.loads(address_file.read_text(encoding="utf-8"))["address"]
        workers = [dask_process("distributed.cli.dask_worker", address, "--nthreads", "1", "--no-nanny",
                                "--no-dashboard") for _ in range(2)]
        yield address, scheduler, workers
    finally:
        for process in (*workers, scheduler):
            if process.poll() is None:
                process.kill()
                process.wait()


def test_a_lost_dask_scheduler_is_one_line_naming_it_and_the_rows_kept(dask_cluster, sweep_spec, tmp_path):
    address, scheduler, _ = dask_cluster
    out = tmp_path / "out"
    sweep = subprocess.Popen(console_script() + ["sweep", str(sweep_spec), "--dask", address, "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=environment(), text=True)
    wait_for_rows(out / "sweep.csv", 1, sweep, timeout=180)
    scheduler.kill()
    _, stderr = sweep.communicate(timeout=120)
    assert sweep.returncode == 1, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert "Traceback" not in stderr and len(errors) == 1, stderr
    assert f"the Dask scheduler {address}: lost" in errors[0]
    kept = rows(out / "sweep.csv")
    assert 1 <= len(kept) < RUNS and f"stopped after {len(kept)} of {RUNS} runs" in errors[0]
    assert "--resume" in errors[0]


def test_a_lost_dask_workers_runs_are_retried_on_the_others(dask_cluster, sweep_spec, tmp_path):
    address, _, (doomed, _) = dask_cluster
    out = tmp_path / "out"
    sweep = subprocess.Popen(console_script() + ["sweep", str(sweep_spec), "--dask", address, "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=environment(), text=True)
    wait_for_rows(out / "sweep.csv", 1, sweep, timeout=180)
    doomed.kill()
    _, stderr = sweep.communicate(timeout=300)
    assert sweep.returncode == 0, stderr
    finished = rows(out / "sweep.csv")
    assert [int(row["run_id"]) for row in finished] == list(range(RUNS))
    assert all(row["status"] == "ok" for row in finished)
