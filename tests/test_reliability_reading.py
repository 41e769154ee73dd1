"""The files a run or a sweep reads, as a hostile environment writes them: a name
given twice in an .ssv or the SSD, a .ssp that unpacks to far more than it holds
(a zip bomb), and file names whose bytes are not UTF-8."""
import copy
import hashlib
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from lxml import etree

import cosim
from cosim.errors import ScenarioError, SystemDescriptionError
from cosim.files import cache_folder
from cosim.system import ssd
from cosim.system.ssd import NS, load_system

ROOT = Path(__file__).resolve().parents[1]
SHORT_DIVE = Path(__file__).with_name("data") / "short_dive.toml"


@pytest.fixture(scope="module")
def ssp(built_ssp):
    """The session's build of the default variants (builds are byte-reproducible: test_fmus checks)."""
    return built_ssp


def edited_archive(ssp, folder, member, edit):
    """A copy of ``ssp`` whose XML file ``member`` went through ``edit(root)``."""
    unpacked = folder / "unpacked"
    with zipfile.ZipFile(ssp) as archive:
        archive.extractall(unpacked)
    tree = etree.parse(str(unpacked / member))
    edit(tree.getroot())
    tree.write(str(unpacked / member), xml_declaration=True, encoding="UTF-8")
    edited = folder / "edited.ssp"
    with zipfile.ZipFile(edited, "w", zipfile.ZIP_DEFLATED) as archive:
        for file in sorted(unpacked.rglob("*")):
            if file.is_file():
                archive.write(file, file.relative_to(unpacked).as_posix())
    return edited


def duplicate(root, path, change=None):
    """Insert a copy of the first element at ``path`` right after it (changed by ``change``)."""
    node = root.find(path, NS)
    twin = copy.deepcopy(node)
    if change:
        change(twin)
    node.addnext(twin)


def test_a_parameter_named_twice_in_an_ssv_is_refused_naming_both(ssp, tmp_path):
    def mass_twice(root):
        duplicate(root, "ssv:Parameters/ssv:Parameter[@name='m']", lambda twin: twin[0].set("value", "99.0"))
    edited = edited_archive(ssp, tmp_path, "resources/gen2_vehicle.ssv", mass_twice)
    with pytest.raises((ScenarioError, SystemDescriptionError)) as refused:
        cosim.run("dive", ssp=edited, stop_time=0.1)
    message = str(refused.value)
    assert "gen2_vehicle.ssv: line " in message and "parameter 'm' named twice (first on line " in message


@pytest.mark.parametrize("path, what", [
    ("ssd:System/ssd:Elements/ssd:Component[@name='vehicle']", "component 'vehicle' named twice"),
    ("ssd:System/ssd:Elements/ssd:Component[@name='vehicle']/ssd:Connectors/ssd:Connector",
     "component 'vehicle': connector 'fin_X' named twice"),
])
def test_a_name_given_twice_in_the_ssd_is_refused_naming_both(ssp, tmp_path, path, what):
    edited = edited_archive(ssp, tmp_path, "SystemStructure.ssd", lambda root: duplicate(root, path))
    with pytest.raises(SystemDescriptionError) as refused:
        load_system(edited, extract_dir=tmp_path / "check")
    message = str(refused.value)
    assert f"{edited}:SystemStructure.ssd: line " in message and what in message and "(first on line " in message


def test_a_zip_bomb_is_refused_before_anything_is_extracted(tmp_path):
    bomb = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as archive:
        archive.writestr("SystemStructure.ssd", "<x/>")
        with archive.open("resources/zeros.bin", "w") as entry:
            block = bytes(2**20)
            for _ in range(64):
                entry.write(block)
    assert bomb.stat().st_size < 2**20   # 64 MiB of zeros in well under 1 MiB
    with pytest.raises(SystemDescriptionError) as refused:
        load_system(bomb, extract_dir=tmp_path / "out")
    assert "entry 'resources/zeros.bin' unpacks to 64 MiB from" in str(refused.value)
    assert "not extracted" in str(refused.value)
    assert not (tmp_path / "out").exists()
    with pytest.raises(SystemDescriptionError, match="not extracted"):
        load_system(bomb)  # into the cache folder's unpacked archives: no entry made either
    digest = hashlib.sha256(bomb.read_bytes()).hexdigest()
    assert not list((cache_folder() / "unpacked" / "systems").glob(digest[:8] + "*"))


def test_an_archive_unpacking_past_the_cap_is_refused(ssp, tmp_path, monkeypatch):
    unpacked = sum(entry.file_size for entry in zipfile.ZipFile(ssp).infolist())
    monkeypatch.setattr(ssd, "MAX_UNPACKED_BYTES", unpacked - 1)
    with pytest.raises(SystemDescriptionError, match=r"unpacks to \d+ MiB, more than the \d+ MiB a system may take"):
        load_system(ssp, extract_dir=tmp_path / "out")
    monkeypatch.setattr(ssd, "MAX_UNPACKED_BYTES", unpacked)
    assert load_system(ssp, extract_dir=tmp_path / "ok").components   # at the cap: read


# -- file names that are not UTF-8 ------------------------------------------------------------------
def console(arguments, cwd):
    """The console script in a subprocess whose stdout refuses what is not UTF-8."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONIOENCODING="utf-8:strict")
    return subprocess.run([sys.executable, "-c", "import sys; from cosim.cli.main import main; sys.exit(main())",
                           *arguments], capture_output=True, cwd=cwd, env=env, timeout=300)


def test_a_scenario_file_whose_name_is_not_utf8_prints_and_plots(tmp_path):
    name = os.fsdecode(b"dive_\xff.toml")
    (tmp_path / name).write_bytes(SHORT_DIVE.read_bytes())
    done = console(["run", name, "--out", "out"], tmp_path)
    assert done.returncode == 0, done.stderr.decode(errors="replace")
    assert b"dive_\\xff" in done.stdout and b"Traceback" not in done.stderr
    written = {os.fsencode(p.name) for p in (tmp_path / "out").iterdir()}
    assert {b"dive_\\xff.csv", b"dive_\\xff.png", b"dive_\\xff_manifest.json"} <= written


def test_a_sweep_spec_whose_name_is_not_utf8_prints_and_plots(tmp_path):
    name = os.fsdecode(b"gains_\xff.toml")
    (tmp_path / name).write_text(f'scenario = "{SHORT_DIVE}"\nmetrics = ["depth at 1.5-2 s"]\n'
                                 '[grid]\n"controller.K_z" = [150.0, 300.0]\n', encoding="utf-8")
    done = console(["sweep", name, "--workers", "1"], tmp_path)
    assert done.returncode == 0, done.stderr.decode(errors="replace")
    assert b"sweep gains_\\xff: 2 runs, 0 failed" in done.stdout
    assert (tmp_path / "out" / os.fsdecode(b"gains_\xff") / "sweep_depth_at_1_5_2_s.png").is_file()
