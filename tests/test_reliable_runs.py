"""A single run or build in a hostile environment: real signals to a real
``uuv-cosim`` process, a real full file system (a small tmpfs, mounted as root),
real symbolic links, concurrent builds, a closed pipe and long runs. Nothing is
lost, nothing is torn, nothing outside ``--out`` is touched, nothing is left in
``$TMPDIR``."""
import errno
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import cosim
import cosim.master.execution
import cosim.master.observers
from cosim.cli import main as cli
from cosim.files import written_aside
from cosim.runner import budget

ROOT = Path(__file__).resolve().parents[1]
POLL_S = 0.02


@pytest.fixture(scope="module")
def ssp(built_ssp):
    """The session's build of the default variants (builds are byte-reproducible: test_fmus checks)."""
    return built_ssp


@pytest.fixture
def private_tmp(tmp_path):
    """A $TMPDIR of the child's own, to see what a run leaves there."""
    folder = tmp_path / "tmpdir"
    folder.mkdir()
    return folder


def start_cli(args, tmpdir, **kwargs):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TMPDIR": str(tmpdir)}
    return subprocess.Popen([sys.executable, "-m", "cosim.cli.main", *map(str, args)], env=env,
                            stdout=kwargs.pop("stdout", subprocess.PIPE), stderr=subprocess.PIPE, text=True,
                            **kwargs)


def wait_until(condition, process, timeout=120):
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, f"the process ended first: {process.communicate()}"
        assert time.monotonic() < deadline, "timed out"
        time.sleep(POLL_S)


def recording(process, tmpdir):
    """True once the run's recorder holds its (unnamed) file of rows in ``tmpdir``:
    it has recorded the first communication point and is stepping."""
    def opened():
        try:
            links = [os.readlink(fd) for fd in Path(f"/proc/{process.pid}/fd").iterdir()]
        except (FileNotFoundError, ProcessLookupError):
            return False
        return any(link.startswith(str(tmpdir)) and link.endswith("(deleted)") for link in links)
    return opened


def csv_rows(path):
    return np.genfromtxt(path, delimiter=",", names=True)


# -- signals -------------------------------------------------------------------------
@pytest.mark.parametrize("moment", ["reset", "after the last step"])
def test_a_signal_between_a_runs_handlers_and_its_steps_still_stops_it(moment, ssp, monkeypatch):
    """A reused execution is reset after the run's signal handlers are in place (a sweep's second
    run, a paper worker's): a signal then, or one after the last step, still stops the run."""
    from cosim.errors import Interrupted
    from cosim.runner.runner import execute, new_execution
    from cosim.scenario.definition import load
    from cosim.system.ssd import load_system

    scenario = load("dive")
    scenario.stop_time = 0.5
    execution = new_execution(load_system(ssp), scenario)
    try:
        assert execute(execution, scenario)[1] is None  # a first run: the next one resets
        method = "reset" if moment == "reset" else "run"
        original = getattr(execution, method)

        def signalled(*args):
            if method == "reset":
                os.kill(os.getpid(), signal.SIGHUP)
            result = original(*args)
            if method == "run":
                os.kill(os.getpid(), signal.SIGHUP)
            return result
        monkeypatch.setattr(execution, method, signalled)
        result, failure = execute(execution, scenario)
        assert isinstance(failure, Interrupted) and failure.signum == signal.SIGHUP
        assert len(result.results) == (1 if moment == "reset" else 51)
    finally:
        execution.terminate()


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc to see the run start stepping")
@pytest.mark.parametrize("signum, status", [(signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGINT, 130)])
def test_a_signal_stops_the_run_at_a_communication_point_and_keeps_the_rows(
        signum, status, ssp, tmp_path, private_tmp):
    out = tmp_path / "out"
    process = start_cli(["run", "dive", "--ssp", ssp, "--stop-time", "600", "--out", out], private_tmp)
    wait_until(recording(process, private_tmp), process)
    time.sleep(0.2)  # into the stepping (a loaded machine may still stop it at t = 0, its first point)
    process.send_signal(signum)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == status, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    stopped_at = float(stderr.split("at t = ")[1].split()[0])
    rows = np.atleast_1d(csv_rows(out / "dive.csv"))
    assert 0 <= stopped_at < 600 and rows["time_s"][-1] == pytest.approx(stopped_at)
    assert f"the {len(rows)} rows recorded are written in {out}" in stderr
    assert (out / "dive_manifest.json").is_file() and "STOPPED EARLY" in (out / "dive_summary.txt").read_text()
    assert list(private_tmp.iterdir()) == []  # the run's folder and the unpacked FMUs are gone


def test_sigterm_while_building_removes_the_temporary_folders(tmp_path, private_tmp):
    out = tmp_path / "out"
    process = start_cli(["run", "dive", "--stop-time", "600", "--out", out], private_tmp)
    wait_until(lambda: any(private_tmp.iterdir()), process)  # the run's temporary folder exists
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 143 and "Traceback" not in stderr, stderr
    assert list(private_tmp.iterdir()) == []


@pytest.mark.parametrize("overrides, status", [([], 0), (["--set", "vehicle.ext_M=20"], 1)])
def test_a_run_leaves_nothing_in_tmpdir(overrides, status, ssp, tmp_path, private_tmp):
    process = start_cli(["run", "dive", "--ssp", ssp, "--stop-time", "10", "--out", tmp_path, *overrides],
                        private_tmp)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == status, stderr
    assert list(private_tmp.iterdir()) == []


# -- a closed pipe --------------------------------------------------------------------
@pytest.mark.parametrize("command", [["show", "vehicle"], ["list"]])
def test_a_reader_that_went_away_ends_the_command_quietly(command, private_tmp):
    read_end, write_end = os.pipe()
    os.close(read_end)  # as `| head -1` once it has its line: every write fails with EPIPE
    try:
        process = start_cli(command, private_tmp, stdout=write_end)
    finally:
        os.close(write_end)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGPIPE
    assert stderr == ""


# -- a full disk ----------------------------------------------------------------------
@pytest.fixture
def small_disk(tmp_path):
    """A 24 MiB tmpfs: room for the disk-space check's margin and a short run's files."""
    mount_point = tmp_path / "disk"
    mount_point.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", str(mount_point)],
                             capture_output=True, text=True)
    if mounted.returncode:
        pytest.skip(f"cannot mount a tmpfs here ({mounted.stderr.strip() or 'not permitted'}): "
                    "the full-disk tests need root")
    yield mount_point
    subprocess.run(["umount", str(mount_point)], check=True)


def fill(folder):
    """Write into ``folder`` until the file system is full."""
    with open(folder / "filler", "wb", buffering=0) as file:
        for size in (2**20, 2**12, 1):
            try:
                while True:
                    file.write(b"\0" * size)
            except OSError as error:
                assert error.errno == errno.ENOSPC
    return folder / "filler"


def fill_after_stepping(monkeypatch, folder):
    original = cosim.master.execution.Execution.run

    def run_then_fill(self, *args, **kwargs):
        original(self, *args, **kwargs)
        fill(folder)

    monkeypatch.setattr(cosim.master.execution.Execution, "run", run_then_fill)


def hidden(folder):
    return [path.name for path in folder.iterdir() if path.name.startswith(".")]


@pytest.mark.parametrize("overwrite", [True, False])
def test_a_full_disk_keeps_the_earlier_result_and_leaves_no_torn_file(
        overwrite, small_disk, ssp, monkeypatch, capsys):
    out = small_disk / "out"
    assert cli.main(["run", "dive", "--ssp", str(ssp), "--stop-time", "2", "--out", str(out)]) == 0
    earlier = {path.name: path.read_bytes() for path in out.iterdir()}
    capsys.readouterr()
    fill_after_stepping(monkeypatch, small_disk)
    status = cli.main(["run", "dive", "--ssp", str(ssp), "--stop-time", "3", "--out", str(out),
                       *(["--overwrite"] if overwrite else [])])
    stderr = capsys.readouterr().err
    assert status == 1
    assert f"could not write {out / ('dive.csv' if overwrite else 'dive_2.csv')} (No space left on device)" in stderr
    assert {path.name: path.read_bytes() for path in out.iterdir()} == earlier  # whole, and nothing else
    fallback = Path(stderr.split("the results are in ")[1].split(";")[0].split()[0])
    assert fallback != out and csv_rows(fallback / "dive.csv")["time_s"][-1] == pytest.approx(3.0)
    assert f"rows recorded are written in {fallback}" in stderr
    for path in fallback.iterdir():
        path.unlink()
    fallback.rmdir()


def test_a_build_on_a_full_disk_keeps_the_earlier_archives_whole(small_disk, capsys):
    out = small_disk / "build"
    lean = ["--python", "system"]  # FMUs without their runtimes: two builds' worth fit on the small disk
    assert cli.main(["build", "--out", str(out), *lean]) == 0
    archives = sorted([out / "gen2_uuv.ssp", *(out / "fmus").glob("*.fmu")])
    assert len(archives) == 7  # the .ssp and the six blocks' FMUs
    earlier = {path: path.read_bytes() for path in archives}
    capsys.readouterr()
    fill(small_disk)
    assert cli.main(["build", "--out", str(out), *lean]) == 1
    stderr = capsys.readouterr().err
    assert "error: could not write " in stderr and "(No space left on device)" in stderr
    assert "Traceback" not in stderr and stderr.count("\n") == 1
    assert sorted(out.rglob("*")) == sorted([*archives, out / "fmus"])  # no hidden file left
    assert {path: path.read_bytes() for path in archives} == earlier


def test_a_report_that_cannot_be_finished_leaves_the_folder_as_it_was(small_disk):
    out = small_disk / "report"
    out.mkdir()
    (out / "report.md").write_text("the earlier report\n")
    with pytest.raises(OSError) as failed:
        with written_aside(out) as staging:
            (staging / "report.md").write_text("the new report\n")
            fill(staging)
            (staging / "figure.png").write_bytes(b"\x89PNG" * 4096)  # the disk is full by now
    assert failed.value.errno == errno.ENOSPC
    assert [p.name for p in out.iterdir()] == ["report.md"]
    assert (out / "report.md").read_text() == "the earlier report\n"


def test_a_run_too_large_for_the_disk_is_refused_before_it_starts(small_disk, ssp, capsys):
    out = small_disk / "out"
    started = time.perf_counter()
    status = cli.main(["run", "dive", "--ssp", str(ssp), "--stop-time", "1000", "--out", str(out)])
    stderr = capsys.readouterr().err
    assert status == 2 and stderr.count("\n") == 1
    assert "--stop-time 1000 s at --step 0.01 s records 100,001 rows" in stderr and "--output-interval" in stderr
    assert f"free in {small_disk}" in stderr
    assert not any(out.glob("dive*")) and time.perf_counter() - started < 30


def test_the_size_estimate_bounds_the_file_written(ssp, tmp_path):
    result = cosim.run("dive", ssp=ssp, stop_time=2, out_dir=tmp_path)
    columns = len(result.results.dtype.names)
    estimate = len(result.results) * columns * budget.BYTES_PER_VALUE["csv"]
    written = result.files["csv"].stat().st_size
    assert estimate / 3 < written <= estimate


# -- symbolic links -------------------------------------------------------------------
def test_a_dangling_link_in_out_creates_nothing_outside(ssp, tmp_path):
    out, outside = tmp_path / "out", tmp_path / "outside"
    out.mkdir()
    outside.mkdir()
    (out / "dive.csv").symlink_to(outside / "dive.csv")
    result = cosim.run("dive", ssp=ssp, stop_time=1, out_dir=out)
    assert list(outside.iterdir()) == [] and (out / "dive.csv").is_symlink()
    assert result.files["csv"] == out / "dive_2.csv"


def test_overwrite_refuses_a_link_naming_it(ssp, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    (out / "dive_manifest.json").symlink_to(notes)
    status = cli.main(["run", "dive", "--ssp", str(ssp), "--stop-time", "1", "--out", str(out), "--overwrite"])
    stderr = capsys.readouterr().err
    assert status == 2 and "dive_manifest.json is a symbolic link" in stderr and "--out" in stderr
    assert notes.read_text() == "my notes\n" and sorted(p.name for p in out.iterdir()) == ["dive_manifest.json"]


def test_a_link_made_during_the_run_is_not_written_through(ssp, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    out.mkdir()
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    original = cosim.master.execution.Execution.run

    def run_then_link(self, *args, **kwargs):
        original(self, *args, **kwargs)
        (out / "dive.csv").symlink_to(notes)

    monkeypatch.setattr(cosim.master.execution.Execution, "run", run_then_link)
    status = cli.main(["run", "dive", "--ssp", str(ssp), "--stop-time", "1", "--out", str(out), "--overwrite"])
    stderr = capsys.readouterr().err
    assert status == 1 and f"{out / 'dive.csv'} is a symbolic link" in stderr
    assert notes.read_text() == "my notes\n" and (out / "dive.csv").is_symlink()
    assert sorted(p.name for p in out.iterdir()) == ["dive.csv"]


def test_a_build_refuses_a_linked_fmus_folder(tmp_path, capsys):
    out, elsewhere = tmp_path / "build", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "fmus").symlink_to(elsewhere)
    assert cli.main(["build", "--out", str(out)]) == 2
    assert f"{out / 'fmus'} is a symbolic link" in capsys.readouterr().err
    assert list(elsewhere.iterdir()) == [] and sorted(p.name for p in out.iterdir()) == ["fmus"]


# -- concurrent builds ----------------------------------------------------------------
def test_concurrent_builds_into_one_folder_give_whole_archives(tmp_path, private_tmp):
    out = tmp_path / "build"
    processes = [start_cli(["build", "--out", out], private_tmp) for _ in range(2)]
    for process in processes:
        _, stderr = process.communicate(timeout=300)
        assert process.returncode == 0, stderr
    archives = [out / "gen2_uuv.ssp", *sorted((out / "fmus").glob("*.fmu"))]
    assert len(archives) == 7  # the .ssp and the six blocks' FMUs
    for archive in archives:
        with zipfile.ZipFile(archive) as opened:
            assert opened.testzip() is None
    assert hidden(out) == [] and hidden(out / "fmus") == []
    assert oct((out / "gen2_uuv.ssp").stat().st_mode & 0o777) == oct(0o666 & ~current_umask())
    assert list(private_tmp.iterdir()) == []


def current_umask():
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# -- long runs ------------------------------------------------------------------------
def test_output_interval_records_every_nth_step_of_the_full_run(ssp):
    full = cosim.run("dive", ssp=ssp, stop_time=2).results
    sparse = cosim.run("dive", ssp=ssp, stop_time=2, output_interval=0.1).results
    assert len(sparse) == 21 and np.array_equal(sparse, full[::10])
    assert sparse["time"] == pytest.approx(np.arange(21) * 0.1)


@pytest.mark.parametrize("value, message", [
    ("0.015", "--output-interval 0.015 s is not a whole number (>= 1) of communication steps of 0.01 s"),
    ("0.001", "--output-interval 0.001 s is not a whole number (>= 1)"),
    ("-1", "--output-interval -1.0: must be a finite number of seconds > 0"),
])
def test_a_bad_output_interval_is_refused_naming_the_flag(value, message, ssp, tmp_path, capsys):
    status = cli.main(["run", "dive", "--ssp", str(ssp), "--output-interval", value, "--out", str(tmp_path)])
    assert status == 2 and message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_rows_past_the_memory_limit_are_read_back_from_disk(ssp, monkeypatch):
    in_memory = cosim.run("dive", ssp=ssp, stop_time=2).results
    monkeypatch.setattr(cosim.master.observers, "FLUSH_ROWS", 7)
    monkeypatch.setattr(cosim.master.observers, "IN_MEMORY_BYTES", 0)
    mapped = cosim.run("dive", ssp=ssp, stop_time=2).results
    assert isinstance(mapped, np.memmap) and not isinstance(in_memory, np.memmap)
    assert np.array_equal(mapped, in_memory)
