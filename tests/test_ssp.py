"""The SSP system description: schema-valid, readable by fmpy, and every bad
input refused before a run with a message naming file, element and name.

The broken systems are copies of the built, extracted .ssp (built once per
module with :func:`cosim.build`) whose SystemStructure.ssd text is edited;
each edit first checks that the text it replaces is there, so a change of the
SSD shows up as a clear failure here rather than as a test that no longer tests.
"""
import shutil
import zipfile

import pytest
from lxml import etree

import cosim
import cosim.master.execution
from cosim.catalog import DEFAULT_VARIANTS, VARIANTS
from cosim.errors import ScenarioError, SystemDescriptionError
from cosim.scenario.definition import Scenario
from cosim.system.ssd import SCHEMA_DIR, SSD_TEMPLATE, load_system, parse_ssd
from cosim.system.ssv import read_ssv

SSD = "SystemStructure.ssd"


# -- fixtures ------------------------------------------------------------------
@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Path of a freshly built gen2_uuv.ssp."""
    return cosim.build(tmp_path_factory.mktemp("ssp_build"))


@pytest.fixture(scope="module")
def extracted(built, tmp_path_factory):
    """The built .ssp extracted into a folder (kept pristine; tests copy it)."""
    folder = tmp_path_factory.mktemp("ssp_extracted") / "system"
    with zipfile.ZipFile(built) as archive:
        archive.extractall(folder)
    return folder


@pytest.fixture
def system_copy(extracted, tmp_path):
    """A private copy of the extracted system for one test to break."""
    folder = tmp_path / "system"
    shutil.copytree(extracted, folder)
    return folder


def edit(folder, old, new, count=1):
    """Replace ``old`` by ``new`` in the copy's SSD (``count`` occurrences must exist)."""
    path = folder / SSD
    text = path.read_text(encoding="utf-8")
    assert text.count(old) >= count, f"the SSD no longer contains {old!r}"
    path.write_text(text.replace(old, new, count), encoding="utf-8")
    return path


def refused(path):
    """The problems load_system reports for ``path`` (it must refuse it)."""
    with pytest.raises(SystemDescriptionError) as caught:
        load_system(path)
    problems = caught.value.problems
    assert problems, "SystemDescriptionError without problems"
    assert str(caught.value) == "\n".join(problems)
    return problems


@pytest.fixture
def no_run(monkeypatch):
    """Fail the test if a run gets as far as instantiating an FMU."""
    def forbidden(self):
        raise AssertionError("the run started although the input should have been refused")
    monkeypatch.setattr(cosim.master.execution.Execution, "instantiate", forbidden)


def quiet_scenario(**changes):
    """A short scenario without metrics (the refusals must come before any run)."""
    scenario = Scenario(name="check", path=None, stop_time=0.1)
    for key, value in changes.items():
        setattr(scenario, key, value)
    return scenario


# -- the good system ---------------------------------------------------------------
def test_template_and_built_ssd_pass_ssp_1_0_schema(extracted):
    schema = etree.XMLSchema(file=str(SCHEMA_DIR / "SystemStructureDescription.xsd"))
    for path in (SSD_TEMPLATE, extracted / SSD):
        tree = etree.parse(str(path))
        assert schema.validate(tree), f"{path}: {schema.error_log}"


def test_parameter_sets_pass_schema_and_bind_every_component(extracted):
    system = parse_ssd(extracted / SSD)
    schema = etree.XMLSchema(file=str(SCHEMA_DIR / "SystemStructureParameterValues.xsd"))
    for component in system.components.values():
        assert component.binding_sources, f"component {component.name} has no parameter binding"
        for source in component.binding_sources:
            path = extracted / source
            assert schema.validate(etree.parse(str(path))), f"{path}: {schema.error_log}"
            # empty only for a block without parameters (the set-point guidance)
            assert read_ssv(path) or not VARIANTS[component.name][DEFAULT_VARIANTS[component.name]].specs(), \
                f"{path} is empty"
    assert read_ssv(extracted / "resources" / "gen2_controller.ssv")["z_com"] == pytest.approx(0.4)


def test_fmpy_reads_built_ssp_with_validation(built, extracted):
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(built), validate=True)
    ours = parse_ssd(extracted / SSD)
    assert [e.name for e in ssd.system.elements] == list(ours.components)
    # the raw connections (fmpy's get_connections() is not used: for an unconnected input
    # connector it repeats the previous input's source, fmpy 0.3.32 ssd.py:688-710)
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector)
            for c in ssd.system.connections] == \
        [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in ours.connections]
    for element in ssd.system.elements:
        component = ours.components[element.name]
        assert element.source == component.source
        assert [(c.name, c.kind) for c in element.connectors] == \
            [(c.name, c.kind) for c in component.connectors.values()]
    controller = next(e for e in ssd.system.elements if e.name == "controller")
    bound = {p.name: p.value for b in controller.parameterBindings
             for s in b.parameterValues for p in s.parameters}
    assert float(bound["z_com"]) == pytest.approx(0.4)


def test_built_ssp_loads_and_checks_clean(built):
    system = load_system(built)
    assert list(system.components) == ["sensors", "guidance", "controller", "fins", "vehicle", "environment"]
    assert system.step_size == pytest.approx(0.01)
    for component in system.components.values():
        assert component.model_description is not None


# -- refused systems ------------------------------------------------------------------
def test_malformed_xml_is_refused(system_copy):
    path = system_copy / SSD
    text = path.read_text(encoding="utf-8")
    path.write_text(text.replace("</ssd:Connections>", "", 1), encoding="utf-8")
    problems = refused(path)
    assert len(problems) == 1
    assert str(path) in problems[0] and "not a readable XML file" in problems[0]
    assert "Connections" in problems[0]  # lxml names the mismatched tag and the line


def test_malformed_ssp_archive_is_refused(tmp_path):
    path = tmp_path / "broken.ssp"
    path.write_bytes(b"not a zip archive")
    problems = refused(path)
    assert str(path) in problems[0] and "not a .ssp archive (not a zip file)" in problems[0]


def test_schema_invalid_kind_is_refused(system_copy):
    path = edit(system_copy, '<ssd:Connector name="z_com" kind="parameter">',
                '<ssd:Connector name="z_com" kind="bogus">')
    problems = refused(path)
    assert len(problems) == 1
    message = problems[0]
    assert message.startswith(f"{path}: line ")
    assert "schema" in message and "Connector" in message and "'kind'" in message and "bogus" in message


def test_connection_to_missing_connector_is_refused(system_copy):
    path = edit(system_copy, 'endElement="controller" endConnector="depth"/>',
                'endElement="controller" endConnector="depth_typo"/>')
    problems = refused(path)
    assert problems == [f"{path}: connection sensors.depth_m -> controller.depth_typo: "
                        "component controller has no connector depth_typo"]


def test_connection_to_missing_component_is_refused(system_copy):
    path = edit(system_copy, 'startElement="sensors" startConnector="depth_m"',
                'startElement="sensorz" startConnector="depth_m"')
    problems = refused(path)
    assert problems == [f"{path}: connection sensorz.depth_m -> controller.depth: no component named sensorz"]


def test_type_mismatch_between_connected_connectors_is_refused(system_copy):
    # controller.depth declared Integer: the connection sensors.depth_m (Real) -> controller.depth
    # is a type mismatch, and the connector also disagrees with the FMU variable (Real, unit m)
    path = system_copy / SSD
    text = path.read_text(encoding="utf-8")
    old = '<ssd:Connector name="depth" kind="input"><ssc:Real unit="m"/></ssd:Connector>'
    assert text.count(old) == 2  # sensors.depth and controller.depth; the controller's is the second
    position = text.index(old, text.index('name="controller"'))
    text = text[:position] + '<ssd:Connector name="depth" kind="input"><ssc:Integer/></ssd:Connector>' \
        + text[position + len(old):]
    path.write_text(text, encoding="utf-8")
    problems = refused(path)
    connection = "connection sensors.depth_m -> controller.depth"
    assert f"{path}: {connection}: type mismatch Real -> Integer" in problems
    assert f"{path}: component controller: connector depth: the FMU's variable is Real, the SSD needs Integer" \
        in problems


def test_unit_mismatch_between_connected_connectors_is_refused(system_copy):
    path = system_copy / SSD
    text = path.read_text(encoding="utf-8")
    old = '<ssd:Connector name="depth" kind="input"><ssc:Real unit="m"/></ssd:Connector>'
    position = text.index(old, text.index('name="controller"'))
    text = text[:position] + old.replace('unit="m"', 'unit="rad"') + text[position + len(old):]
    path.write_text(text, encoding="utf-8")
    problems = refused(path)
    assert sorted(problems) == sorted([
        f"{path}: connection sensors.depth_m -> controller.depth: unit mismatch m -> rad",
        f"{path}: component controller: connector depth: the FMU's variable has unit m, the SSD needs rad",
    ])


def test_connector_unit_differing_from_fmu_variable_is_refused(system_copy):
    # z_com is not connected: only the connector-vs-FMU check can catch this
    path = edit(system_copy, '<ssd:Connector name="z_com" kind="parameter"><ssc:Real unit="m"/>',
                '<ssd:Connector name="z_com" kind="parameter"><ssc:Real unit="rad"/>')
    problems = refused(path)
    assert problems == [f"{path}: component controller: connector z_com: the FMU's variable has unit m, "
                        "the SSD needs rad"]


def test_connector_that_is_no_fmu_variable_is_refused(system_copy):
    path = edit(system_copy, '<ssd:Connector name="z_com" kind="parameter">',
                '<ssd:Connector name="z_set" kind="parameter">')
    problems = refused(path)
    assert problems == [f"{path}: component controller: connector z_set: the FMU has no such variable "
                        "(the SSD needs parameter Real in m)"]


def test_missing_fmu_is_refused(system_copy):
    (system_copy / "resources" / "UuvFins.fmu").unlink()
    problems = refused(system_copy / SSD)
    assert len(problems) == 1
    assert problems[0].startswith(f"{system_copy / SSD}: component fins: FMU resources/UuvFins.fmu not found")


def test_broken_ssd_is_refused_by_run_before_any_fmu_starts(system_copy, no_run):
    path = edit(system_copy, 'startConnector="depth_m"', 'startConnector="depth_mm"')
    with pytest.raises(SystemDescriptionError, match="has no connector depth_mm"):
        cosim.run(quiet_scenario(), ssp=path)


# -- refused scenarios ----------------------------------------------------------------
def test_unknown_parameter_name_is_refused(built, no_run):
    with pytest.raises(ScenarioError) as caught:
        cosim.run(quiet_scenario(), ssp=built, overrides={"vehicle.nonexistent": 1})
    assert "overrides: component vehicle has no parameter or input 'nonexistent' " \
           "(`uuv-cosim show vehicle` lists them)" == str(caught.value)


def test_unknown_component_in_parameter_is_refused(built, no_run):
    with pytest.raises(ScenarioError, match=r"overrides: no component 'boat'"):
        cosim.run(quiet_scenario(), ssp=built, overrides={"boat.m": 1})


def test_scenario_with_unknown_key_is_refused(built, tmp_path, no_run):
    path = tmp_path / "typo.toml"
    path.write_text('stop_time = 1.0\nstep_sise = 0.01\n', encoding="utf-8")
    with pytest.raises(ScenarioError) as caught:
        cosim.run(str(path), ssp=built)
    message = str(caught.value)
    assert message.startswith(f"{path}: unknown key(s) step_sise")
    assert "step_size" in message  # the allowed keys are listed


def test_schedule_entry_with_unknown_key_is_refused(built, tmp_path, no_run):
    path = tmp_path / "typo_schedule.toml"
    path.write_text('stop_time = 1.0\n[[schedule]]\ntime = 0.5\nset = "controller.z_com"\n'
                    'value = 0.1\nramp_time = 1.0\n', encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"\[\[schedule\]\] #1: unknown key\(s\) ramp_time") as caught:
        cosim.run(str(path), ssp=built)
    assert str(path) in str(caught.value)


def test_schedule_targeting_missing_variable_is_refused(built, tmp_path, no_run):
    path = tmp_path / "bad_target.toml"
    path.write_text('stop_time = 1.0\n[[schedule]]\ntime = 0.5\nset = "controller.z_target"\nvalue = 0.1\n',
                    encoding="utf-8")
    with pytest.raises(ScenarioError) as caught:
        cosim.run(str(path), ssp=built)
    assert str(caught.value) == (f"{path}: schedule sets controller.z_target, "
                                 "which is not an input or tunable parameter of any component")


def test_schedule_targeting_connected_input_is_refused(built, tmp_path, no_run):
    path = tmp_path / "driven.toml"
    path.write_text('stop_time = 1.0\n[[schedule]]\ntime = 0.5\nset = "fins.U"\nvalue = 0.1\n',
                    encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"schedule sets fins\.U, which a connection already drives"):
        cosim.run(str(path), ssp=built)
