"""The build cache (cosim/system/cache.py): a second build with nothing changed comes from
the cache, byte for byte; a changed source that an FMU bundles builds afresh, one it does
not bundle does not; --rebuild forces; a damaged entry is detected and built again; two
runs at once both succeed; a cache folder that cannot be written is warned of and skipped.
Each test has a cache folder of its own (UUV_COSIM_CACHE), most start from a copy of one
entry built once for the module."""
import hashlib
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import cosim
from cosim.catalog import DEFAULT_VARIANTS, VARIANTS, parse_fmi, parse_use
from cosim.errors import BuildCacheWarning
from cosim.fmu import build as fmu_build
from cosim.fmu import sources
from cosim.system import cache
from cosim.system.cache import CACHE_VARIABLE, ENTRY_RECORD, cache_folder, cached_build, entry_key
from cosim.system.ssd import SSP_NAME

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def warm_cache(tmp_path_factory):
    """A cache folder holding the default build, and that build."""
    folder = tmp_path_factory.mktemp("warm_cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(CACHE_VARIABLE, str(folder))
        built = cached_build(tmp_path_factory.mktemp("first"))
    assert not built.from_cache
    return folder, built


@pytest.fixture
def cache_copy(warm_cache, tmp_path, monkeypatch):
    """A copy of the warm cache, this test's own; (folder, the entry of the default build)."""
    folder, built = warm_cache
    copy = tmp_path / "cache"
    shutil.copytree(folder, copy)
    monkeypatch.setenv(CACHE_VARIABLE, str(copy))
    return copy, copy / "builds" / built.key


def _whole(entry):
    """Every file of an entry matches its record, and every archive reads to its end."""
    record = json.loads((entry / ENTRY_RECORD).read_text())
    for name, digest in record["files"].items():
        assert hashlib.sha256((entry / name).read_bytes()).hexdigest() == digest, name
        with zipfile.ZipFile(entry / name) as archive:
            assert archive.testzip() is None, name
    return record


def test_a_second_build_with_nothing_changed_is_the_first_byte_for_byte(cache_copy, warm_cache, tmp_path):
    _, first = warm_cache
    second = cached_build(tmp_path / "second", fmus=True)
    assert second.from_cache and second.key == first.key
    assert second.ssp.read_bytes() == first.ssp.read_bytes()
    record = _whole(cache_copy[1])
    assert sorted(record["files"]) == sorted([SSP_NAME] + [  # every block's default FMU
        f"fmus/{VARIANTS[block][variant].identifier}.fmu" for block, variant in DEFAULT_VARIANTS.items()])
    for name in record["files"]:  # what a caller takes is what the entry holds
        assert (tmp_path / "second" / name).read_bytes() == (cache_copy[1] / name).read_bytes()


def test_a_run_says_in_its_manifest_whether_its_build_came_from_the_cache(cache_copy, tmp_path):
    folder, entry = cache_copy
    shutil.rmtree(folder)
    first = cosim.run("dive", stop_time=0.5, out_dir=tmp_path)
    second = cosim.run("dive", stop_time=0.5, out_dir=tmp_path)
    manifests = [json.loads(result.files["manifest"].read_text())["build"] for result in (first, second)]
    assert manifests == [{"from_cache": False, "key": entry.name, "cache_entry": str(entry)},
                         {"from_cache": True, "key": entry.name, "cache_entry": str(entry)}]
    assert first.fmus == second.fmus  # the same FMUs, by their SHA-256
    assert first.results.tobytes() == second.results.tobytes()


def test_a_sweep_says_in_its_manifest_whether_its_builds_came_from_the_cache(cache_copy, tmp_path):
    folder, entry = cache_copy
    shutil.rmtree(folder)
    spec = {"scenario": "dive", "stop_time": 0.1, "grid": {"controller.K_z": [300.0]}}
    for out in ("first", "second"):
        cosim.sweep(spec, workers=1, out_dir=tmp_path / out)
    manifests = [json.loads((tmp_path / out / "manifest.json").read_text())["systems"][0]["build"]
                 for out in ("first", "second")]
    assert manifests == [{"from_cache": False, "key": entry.name, "cache_entry": str(entry)},
                         {"from_cache": True, "key": entry.name, "cache_entry": str(entry)}]


def test_a_changed_source_that_an_fmu_bundles_builds_afresh(cache_copy, tmp_path, monkeypatch):
    model = tmp_path / "fmus"
    shutil.copytree(sources.SOURCE_ROOT, model, ignore=shutil.ignore_patterns("__pycache__"))
    for module in (sources, fmu_build):
        monkeypatch.setattr(module, "SOURCE_ROOT", model)
    unchanged = cached_build(tmp_path / "same")  # the same bytes elsewhere: the same key
    assert unchanged.from_cache and unchanged.key == cache_copy[1].name

    with (model / "fins" / "model_flapping.py").open("a") as file:  # not in the default fins FMU
        file.write("\n# an edit of another variant\n")
    assert cached_build(tmp_path / "other").key == cache_copy[1].name

    with (model / "fins" / "model.py").open("a") as file:
        file.write("\n# an edit the default fins FMU carries\n")
    changed = cached_build(tmp_path / "changed", fmus=True)
    assert not changed.from_cache and changed.key != cache_copy[1].name
    with zipfile.ZipFile(tmp_path / "changed" / "fmus" / "UuvFins.fmu") as archive:
        assert archive.read("resources/uuv_cosim_fins/fins/model.py").endswith(
            b"# an edit the default fins FMU carries\n")
    assert cached_build(tmp_path / "again").from_cache


def test_rebuild_builds_afresh_and_gives_the_same_bytes(cache_copy, tmp_path):
    _, entry = cache_copy
    before = os.stat(entry).st_ino
    rebuilt = cached_build(tmp_path / "rebuilt", rebuild=True)
    assert not rebuilt.from_cache and rebuilt.key == entry.name
    assert os.stat(entry).st_ino != before  # a new entry renamed into place
    _whole(entry)
    assert rebuilt.ssp.read_bytes() == (entry / SSP_NAME).read_bytes()
    assert [path.name for path in entry.parent.iterdir()] == [entry.name]  # nothing left aside


@pytest.mark.parametrize("damage", ["truncated ssp", "missing fmu", "torn record"])
def test_a_damaged_entry_is_built_again_never_used(damage, cache_copy, tmp_path):
    _, entry = cache_copy
    if damage == "truncated ssp":
        data = (entry / SSP_NAME).read_bytes()
        (entry / SSP_NAME).write_bytes(data[:len(data) // 2])
    elif damage == "missing fmu":
        (entry / "fmus" / "UuvVehicle.fmu").unlink()
    else:
        (entry / ENTRY_RECORD).write_text('{"key": "')
    with pytest.warns(BuildCacheWarning, match=f"build cache entry {entry} is damaged"):
        built = cached_build(tmp_path / "out", fmus=True)
    assert not built.from_cache
    _whole(entry)
    with zipfile.ZipFile(built.ssp) as archive:
        assert archive.testzip() is None
    assert cached_build(tmp_path / "next").from_cache


def test_two_runs_at_once_with_an_empty_cache_both_succeed(tmp_path):
    env = {**os.environ, CACHE_VARIABLE: str(tmp_path / "cache"), "PYTHONPATH": str(ROOT)}
    script = ("import sys; from cosim.system.cache import cached_build; "
              "print(cached_build(sys.argv[1], fmus=True).key)")
    runs = [subprocess.Popen([sys.executable, "-c", script, str(tmp_path / f"out{i}")], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(2)]
    outputs = [run.communicate(timeout=600) for run in runs]
    assert [run.returncode for run in runs] == [0, 0], outputs
    keys = {stdout.strip() for stdout, _ in outputs}
    assert len(keys) == 1
    builds = tmp_path / "cache" / "builds"
    assert [path.name for path in builds.iterdir()] == list(keys)  # one entry, nothing left aside
    _whole(builds / keys.pop())
    for name in ["gen2_uuv.ssp", *(f"fmus/{p.name}" for p in (tmp_path / "out0" / "fmus").iterdir())]:
        assert (tmp_path / "out0" / name).read_bytes() == (tmp_path / "out1" / name).read_bytes()


def test_a_cache_folder_that_cannot_be_written_is_warned_of_and_skipped(tmp_path, monkeypatch):
    blocker = tmp_path / "a file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(CACHE_VARIABLE, str(blocker))
    with pytest.warns(BuildCacheWarning, match=f"build cache {blocker / 'builds'} \\(UUV_COSIM_CACHE\\)"):
        built = cached_build(tmp_path / "out")
    assert not built.from_cache and built.entry is None
    with zipfile.ZipFile(built.ssp) as archive:
        assert archive.testzip() is None
    assert blocker.read_text() == "not a folder"


def test_the_key_follows_the_python_the_packages_and_the_compiler(tmp_path, monkeypatch):
    choices, versions = parse_use(None), parse_fmi(None)

    def key():
        return entry_key(choices, versions, tmp_path / "memo")[1]

    base = key()
    assert key() == base and len(base) == 32
    assert entry_key(parse_use(["fins=flapping"]), versions, tmp_path / "memo")[1] != base
    assert entry_key(choices, parse_fmi(["fins=3"]), tmp_path / "memo")[1] != base
    monkeypatch.setattr(sys, "version", sys.version + " (another build)")
    assert key() != base
    monkeypatch.undo()
    monkeypatch.setattr(cache, "installed_version", lambda name: "0.0.0")
    assert key() != base
    monkeypatch.undo()
    monkeypatch.setenv("CC", sys.executable)  # another file as the compiler
    assert key() != base
    monkeypatch.undo()
    assert key() == base


def test_the_cache_folder_follows_the_xdg_rule(tmp_path, monkeypatch):
    monkeypatch.delenv(CACHE_VARIABLE, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert cache_folder() == tmp_path / "home" / ".cache" / "uuv-cosim"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")
    assert cache_folder() == tmp_path / "home" / ".cache" / "uuv-cosim"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_folder() == tmp_path / "xdg" / "uuv-cosim"
    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "mine"))
    assert cache_folder() == tmp_path / "mine"


def test_rebuild_with_a_built_ssp_is_refused_in_one_line(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "cosim.cli.main", "run", "dive", "--ssp", "x.ssp", "--rebuild"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr == ("error: --rebuild cannot apply to a built --ssp x.ssp: it rebuilds the system a run "
                           "builds (without --ssp or --fmu)\n")
