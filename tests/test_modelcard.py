"""The model card docs/model.md is current, and every parameter of every block
has a value and a source of a known kind in both parameter sets."""
import json
import math
from pathlib import Path

import pytest

from cosim.cli import main as cli
from cosim.reports import card_numbers, derivation, modelcard

ROOT = Path(__file__).resolve().parent.parent
CARD = ROOT / "docs" / "model.md"
PARAMETER_FILES = sorted((ROOT / "fmus").glob("*/parameters.json"))
SETS = ("gen2", "gen1")
SOURCE_KINDS = ("paper", "derived", "calibrated", "assumed", "chosen", "interface", "ideal")

# Sources that start with none of SOURCE_KINDS. They are reported, not fixed here: the
# parameter files belong to the blocks. Strict: once a file is fixed, its entry must go.
NONCONFORMING_SOURCES = {}


def _parameters():
    """(block, name, entry) for every parameter of every parameters.json."""
    for path in PARAMETER_FILES:
        document = json.loads(path.read_text(encoding="utf-8"))
        for name, entry in document["parameters"].items():
            yield path.parent.name, name, entry


PARAMETERS = list(_parameters())


def _source_cases():
    for block, name, entry in PARAMETERS:
        for set_name in SETS:
            marks = ()
            if (block, name) in NONCONFORMING_SOURCES:
                marks = pytest.mark.xfail(strict=True, reason=NONCONFORMING_SOURCES[block, name])
            yield pytest.param(block, name, set_name, entry["sources"].get(set_name),
                               id=f"{block}.{name}.{set_name}", marks=marks)


@pytest.fixture(scope="module")
def card():
    return CARD.read_text(encoding="utf-8")


def _section(card_text, block):
    """The card's reference section of one block (from its heading to the next block's)."""
    start = card_text.index(f"\n### {block}: ")
    end = card_text.find("\n### ", start + 1)
    return card_text[start:] if end < 0 else card_text[start:end]


def _rows(section):
    """{first cell: cells} of every table row in a section."""
    rows = {}
    for line in section.splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            rows[cells[0].split("`")[1]] = cells
    return rows


def test_every_block_has_a_parameter_file_and_a_card_section():
    blocks = ["controller", "environment", "fins", "guidance", "sensors", "vehicle"]
    assert sorted(p.parent.name for p in PARAMETER_FILES) == blocks
    assert sorted(b.name for b in modelcard.blocks()) == blocks


def test_card_is_up_to_date(card):
    assert card == modelcard.render(), "docs/model.md is out of date: run `uuv-cosim modelcard`"


@pytest.mark.parametrize("block", [b.name for b in modelcard.blocks()])
def test_card_lists_every_parameter_and_port_with_both_values(card, block):
    section = _section(card, block)
    rows = _rows(section)
    spec_block = {b.name: b for b in modelcard.blocks()}[block]
    for name, spec in spec_block.specs.items():
        assert name in rows, f"parameter {block}.{name} is missing from docs/model.md"
        cells = rows[name]
        assert cells[2] == modelcard.format_value(spec.values["gen2"], spec.type), f"{block}.{name} gen2"
        assert cells[3] == modelcard.format_value(spec.values["gen1"], spec.type), f"{block}.{name} gen1"
    for port in spec_block.slave.inputs + spec_block.slave.outputs:
        assert port.name in rows, f"port {block}.{port.name} is missing from docs/model.md"


@pytest.mark.parametrize("block, name, entry", [pytest.param(*p, id=f"{p[0]}.{p[1]}") for p in PARAMETERS])
def test_every_parameter_has_unit_description_and_both_sets(block, name, entry):
    assert isinstance(entry["unit"], str)
    assert entry["description"].strip(), f"{block}.{name} has no description"
    for set_name in SETS:
        assert set_name in entry["values"], f"{block}.{name} has no {set_name} value"
        assert set_name in entry["sources"], f"{block}.{name} has no {set_name} source"


@pytest.mark.parametrize("block, name, set_name, source", list(_source_cases()))
def test_every_source_is_of_a_known_kind(block, name, set_name, source):
    assert source and source.strip(), f"{block}.{name} [{set_name}] has an empty source"
    assert source.startswith(SOURCE_KINDS), (
        f"{block}.{name} [{set_name}] source {source!r} starts with none of {', '.join(SOURCE_KINDS)}")


def test_calibration_table_covers_exactly_the_calibrated_parameters():
    calibrated = {(block, name, set_name) for block, name, entry in PARAMETERS
                  for set_name in SETS if entry["sources"][set_name].startswith("calibrated")}
    tabled = {(c.block, name, c.set_name) for c in card_numbers.CALIBRATIONS for name in c.names}
    assert tabled == calibrated


@pytest.mark.parametrize("set_name", SETS)
def test_parameter_files_reproduce_the_open_loop_targets(set_name):
    """The closed-form steady states of the parameter files are the calibration targets."""
    steady = card_numbers.open_loop_steady_states(set_name)
    for key in ("heave", "yaw", "surge"):
        target = derivation.PAPER[f"{key}_{set_name}"]
        assert math.isclose(steady[key], target, rel_tol=1e-9), f"{set_name} {key}: {steady[key]} != {target}"


def test_prose_quotes_the_derived_values(card):
    derived = derivation.derive_all()
    cd = modelcard.format_value(derived["gen2"]["calibration"]["Cd_cross"], digits=3)
    zw = modelcard.format_value(derived["gen2"]["vehicle"]["Zw"], digits=4)
    assert f"C_dc = {cd}" in card
    assert f"Zw = -(F + Zww w^2) / w = {zw} kg/s" in card


def test_check_mode_reports_a_stale_card(tmp_path):
    path = tmp_path / "model.md"
    assert cli.main(["modelcard", "--check", "--output", str(path)]) == 1        # missing
    path.write_text("stale\n", encoding="utf-8")
    assert cli.main(["modelcard", "--check", "--output", str(path)]) == 1        # out of date
    assert cli.main(["modelcard", "--output", str(path)]) == 0
    assert cli.main(["modelcard", "--check", "--output", str(path)]) == 0
    assert path.read_text(encoding="utf-8") == modelcard.render()


def test_card_quotes_the_realistic_sensors_data_sheet_values(card):
    """The sample-period prose names the realistic variant with its values from realistic.json."""
    from fmus.sensors.model_realistic import SPECS as REALISTIC
    prose = " ".join(card.split())          # the prose wraps wherever the numbers end
    assert "do not contain yet" not in prose
    assert "`--use sensors=realistic`" in prose
    depth_cm = modelcard.format_value(100 * REALISTIC["depth_resolution"].default, digits=3)
    assert f"resolution {depth_cm} cm" in prose
    compass_hz = modelcard.format_value(1 / REALISTIC["T_compass"].default, digits=3)
    assert f"at its {compass_hz} Hz default rate" in prose
