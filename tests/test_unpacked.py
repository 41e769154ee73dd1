"""Archives unpacked once (cosim/system/unpacked.py): a .ssp and its FMUs are unpacked into
the cache folder once per content and shared by every copy of the same bytes and every
execution; an entry in use is never pruned, one no longer used is; two processes unpacking
at once leave one whole entry; where the cache folder cannot be written the archive goes
into a temporary folder, removed after use. Each test has a cache folder of its own."""
import gc
import hashlib
import os
import shutil
import subprocess
import sys
import time
import zipfile

import pytest

from cosim.errors import BuildCacheWarning
from cosim.files import ABANDONED_AFTER_S, CACHE_VARIABLE
from cosim.fmu.runtime import RUNTIME_FOLDER
from cosim.master.execution import Execution
from cosim.runner.results import fmu_checksums
from cosim.system import unpacked
from cosim.system.ssd import describe_source, load_system


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv(CACHE_VARIABLE, str(folder))
    return folder


def _entries(cache, kind):
    folder = cache / "unpacked" / kind
    return sorted(path.name for path in folder.iterdir()) if folder.exists() else []


def _other_ssp(built_ssp, path, note):
    """A copy of the built .ssp with one more file in it: other bytes, the same system."""
    shutil.copy(built_ssp, path)
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("documentation/note.txt", note)
    return path


def test_a_ssp_is_unpacked_once_for_every_copy_of_its_bytes(built_ssp, cache, tmp_path):
    first, second = tmp_path / "a.ssp", tmp_path / "elsewhere" / "b.ssp"
    second.parent.mkdir()
    shutil.copy(built_ssp, first)
    shutil.copy(built_ssp, second)
    system = load_system(first)
    digest = hashlib.sha256(first.read_bytes()).hexdigest()
    assert system.root == cache / "unpacked" / "systems" / digest[:unpacked.KEY_LENGTH]
    ssd = os.stat(system.root / "SystemStructure.ssd")
    again = load_system(second)
    assert again.root == system.root and _entries(cache, "systems") == [system.root.name]
    assert os.stat(again.root / "SystemStructure.ssd").st_ino == ssd.st_ino  # not unpacked again
    # messages name the archive the user gave, not the cache
    assert describe_source(again, again.path) == f"{second}:SystemStructure.ssd"
    # the digests the entry recorded are the FMUs' own
    with zipfile.ZipFile(first) as archive:
        for name, component in system.components.items():
            inside = component.fmu_path.relative_to(system.root.resolve()).as_posix()
            assert fmu_checksums(again)[name]["sha256"] == hashlib.sha256(archive.read(inside)).hexdigest()


def test_the_fmus_are_unpacked_once_for_every_execution_without_the_python_they_carry(built_ssp, cache):
    system = load_system(built_ssp)
    executions = [Execution(system), Execution(system)]
    for execution in executions:
        execution.instantiate()
    folders = [{name: unpacked.folder for name, unpacked in e._unpacked.items()} for e in executions]
    assert folders[0] == folders[1] and len(_entries(cache, "fmus")) == len(system.components)
    for folder in folders[0].values():
        assert (folder / "modelDescription.xml").is_file()
        assert not (folder / "resources" / RUNTIME_FOLDER).exists()
    for execution in executions:
        execution.terminate()
    assert all(folder.is_dir() for folder in folders[0].values())  # kept for the next run


def test_an_entry_in_use_is_never_pruned_and_one_no_longer_used_is(built_ssp, cache, tmp_path, monkeypatch):
    monkeypatch.setitem(unpacked.KEPT_ENTRIES, "systems", 1)
    held = load_system(_other_ssp(built_ssp, tmp_path / "held.ssp", "held"))
    time.sleep(0.01)  # the entries' use times differ
    dropped = load_system(_other_ssp(built_ssp, tmp_path / "dropped.ssp", "dropped"))
    assert held.root.is_dir()  # beyond the one kept, but in use
    assert (held.root / "SystemStructure.ssd").is_file()
    held_root, dropped_root = held.root, dropped.root
    del held, dropped
    gc.collect()
    time.sleep(0.01)
    newest = load_system(_other_ssp(built_ssp, tmp_path / "newest.ssp", "newest"))
    assert not held_root.exists() and not dropped_root.exists()
    assert _entries(cache, "systems") == [newest.root.name]


def test_two_unpacking_the_same_archive_at_once_leave_one_whole_entry(cache):
    entries = cache / "unpacked" / "systems"
    entry = entries / ("0" * unpacked.KEY_LENGTH)

    def unpack(folder):
        (folder / "SystemStructure.ssd").write_text("whole")
        return {}
    unpacked._store(entries, entry, unpack)
    unpacked._store(entries, entry, unpack)  # the second rename finds the first's entry: it stands
    assert _entries(cache, "systems") == [entry.name]
    assert (entry / "SystemStructure.ssd").read_text() == "whole"
    assert unpacked._locked(entry).folder == entry


def test_a_killed_unpacking_is_removed_after_an_hour_and_never_taken(cache):
    entries = cache / "unpacked" / "fmus"
    entries.mkdir(parents=True)
    old, recent = entries / ".abc.old.partial", entries / ".abc.new.partial"
    old.mkdir()
    recent.mkdir()
    an_hour_ago = time.time() - ABANDONED_AFTER_S - 10
    os.utime(old, (an_hour_ago, an_hour_ago))
    assert unpacked._locked(entries / "abc") is None  # a partial folder is no entry
    unpacked._store(entries, entries / "abc", lambda folder: {})
    assert not old.exists() and recent.exists()


def test_an_unwritable_cache_folder_unpacks_into_a_temporary_folder_removed_after_use(built_ssp, tmp_path,
                                                                                    monkeypatch):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    monkeypatch.setenv(CACHE_VARIABLE, str(blocker))
    system = load_system(built_ssp)
    root = system.root
    assert root.is_dir() and not root.is_relative_to(blocker)
    execution = Execution(system)
    execution.instantiate()
    fmu_folders = [u.folder for u in execution._unpacked.values()]
    assert all(folder.is_dir() for folder in fmu_folders)
    execution.terminate()
    assert not any(folder.exists() for folder in fmu_folders)
    del system, execution
    gc.collect()
    assert not root.exists()


def test_a_file_is_hashed_again_unless_it_is_the_same_settled_file(tmp_path, monkeypatch):
    from cosim import files
    reads = []
    real_digest = hashlib.file_digest
    monkeypatch.setattr(files.hashlib, "file_digest", lambda *a: reads.append(1) or real_digest(*a))
    path = tmp_path / "system.ssp"
    path.write_bytes(b"first")
    first = files.file_digest(path)
    assert files.file_digest(path) == first and len(reads) == 2  # just written: its time may not change
    settled = time.time() - 10
    os.utime(path, (settled, settled))
    files.file_digest(path)
    assert files.file_digest(path) == first and len(reads) == 3  # settled and unchanged: not read again
    path.write_bytes(b"other")  # the same size, written anew: another time
    os.utime(path, (settled + 1, settled + 1))
    assert files.file_digest(path) == hashlib.sha256(b"other").hexdigest() and len(reads) == 4


def test_a_second_load_reads_no_model_description_nor_parameter_set_again(built_ssp, cache, monkeypatch):
    # a scripted loop of runs loads its system for each: what the first load read is kept,
    # by the FMU's digest (model descriptions) and the file's identity (parameter sets)
    import fmpy

    from cosim.system import ssv
    first = load_system(built_ssp)
    ssv_path = ssv.bound_parameter_file(first, "vehicle", "gen2")
    time.sleep(files_settled_s())  # the unpacked files are new: trusted by their stat only once settled
    ssv.read_ssv(ssv_path)
    reads = []
    real_read, real_parse = fmpy.read_model_description, ssv.parse_valid
    monkeypatch.setattr(fmpy, "read_model_description", lambda *a, **k: reads.append(a) or real_read(*a, **k))
    monkeypatch.setattr(ssv, "parse_valid", lambda *a, **k: reads.append(a) or real_parse(*a, **k))
    again = load_system(built_ssp)
    values = ssv.read_ssv(ssv_path)
    name = next(iter(values))
    values[name] = "changed"  # the caller's copy: the next read gives the file's values
    assert ssv.read_ssv(ssv_path)[name] != "changed"
    assert reads == []
    for component in again.components.values():  # the digests from the unpacked entry's record
        assert component.fmu_sha256 == first.components[component.name].fmu_sha256
        assert component.fmu_sha256 == hashlib.sha256(component.fmu_path.read_bytes()).hexdigest()


def files_settled_s():
    from cosim.files import SETTLED_NS
    return SETTLED_NS / 1e9 + 0.1


def test_a_damaged_entry_is_warned_of_and_unpacked_again(built_ssp, cache):
    system = load_system(built_ssp)
    execution = Execution(system)
    execution.instantiate()
    vehicle = execution._unpacked[str(system.components["vehicle"].fmu_path)].folder
    execution.terminate()
    root = system.root
    del system, execution
    gc.collect()
    (root / "SystemStructure.ssd").unlink()  # a file of the .ssp's entry gone
    model = vehicle / "modelDescription.xml"
    model.write_bytes(model.read_bytes()[:100])  # one of an FMU's entry cut short
    with pytest.warns(BuildCacheWarning, match=r"unpacked archive .* is damaged \(.*SystemStructure.ssd is missing"):
        system = load_system(built_ssp)
    assert (root / "SystemStructure.ssd").is_file()
    execution = Execution(system)
    with pytest.warns(BuildCacheWarning, match="modelDescription.xml is not the size it was unpacked with"):
        execution.instantiate()
    execution.terminate()
    assert model.stat().st_size > 100
    del system, execution
    gc.collect()
    (root / unpacked.RECORD).unlink()  # no record: nobody can hold the entry, and it is not whole
    with pytest.warns(BuildCacheWarning, match="its record unpacked.json is missing"):
        system = load_system(built_ssp)
    assert (root / unpacked.RECORD).is_file() and system.root == root


CONCURRENT_RUN = """
import sys
import cosim
result = cosim.run("dive", ssp=sys.argv[1], stop_time=1.0, write_files=False)
print(float(result.results["vehicle.depth"][-1]))
"""


def test_two_processes_unpacking_the_same_archive_at_once_both_run(built_ssp, cache, tmp_path):
    ssp = tmp_path / "fresh.ssp"
    shutil.copy(built_ssp, ssp)
    env = {**os.environ, CACHE_VARIABLE: str(cache)}
    runs = [subprocess.Popen([sys.executable, "-c", CONCURRENT_RUN, str(ssp)], env=env, text=True,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(2)]
    outputs = [run.communicate(timeout=300) for run in runs]
    assert [run.returncode for run in runs] == [0, 0], [err for _, err in outputs]
    assert outputs[0][0] == outputs[1][0]
    assert len(_entries(cache, "systems")) == 1 and len(_entries(cache, "fmus")) == 6  # no hidden folder left
