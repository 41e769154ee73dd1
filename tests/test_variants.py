"""Block variants: one topology, swappable fidelity, interface checks."""
import itertools
import math
import shutil
import zipfile

import numpy as np
import pytest
from toy_builder import build_toy

import cosim
from cosim import build
from cosim.catalog import DEFAULT_VARIANTS, VARIANTS, parse_use
from cosim.errors import VariantError
from cosim.system.interface import interface_mismatches
from cosim.system.ssd import SSD_TEMPLATE, load_system, parse_ssd
from fmus.fins.model import QuasiSteadyFins
from fmus.fins.model_flapping import FlappingFins


# -- flapping fins ------------------------------------------------------------------
def test_flapping_cycle_average_is_the_quasi_steady_value():
    flapping, quasi = FlappingFins(), QuasiSteadyFins()
    period = 1.0 / flapping.params["f_gait"]
    phi, kappa, U = [45.0, -20.0, 10.0, 0.0], [1.0, 0.4, 0.0, 0.7], 0.35
    # the step means over any partition of a cycle average to the cycle mean, exactly
    edges = np.sort(np.concatenate([[0.0, period], np.random.default_rng(3).uniform(0, period, 37)]))
    thrust = sum(np.array(flapping.fin_forces_over(phi, kappa, U, a, b - a)[0]) * (b - a)
                 for a, b in zip(edges, edges[1:]))
    lift = sum(np.array(flapping.fin_forces_over(phi, kappa, U, a, b - a)[1]) * (b - a)
               for a, b in zip(edges, edges[1:]))
    expected_thrust, expected_lift = quasi.fin_forces(phi, kappa, U)
    np.testing.assert_allclose(thrust / period, expected_thrust, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lift / period, expected_lift, rtol=0, atol=1e-12)


def test_flapping_thrust_has_peaks_and_negative_dips_like_fig5():
    fins = FlappingFins()
    t = np.linspace(0, 1 / fins.params["f_gait"], 500)
    thrust = np.array([fins.fin_forces_over([0] * 4, [1] * 4, 0.0, ti, 0.0)[0][0] for ti in t])
    assert thrust.max() > 1.8 * 1.76   # peaks about twice the 1.76 N mean
    assert thrust.min() < 0.0          # brief negative dips
    assert np.mean(thrust < 0) < 0.25  # brief


@pytest.fixture(scope="module")
def surge_runs(tmp_path_factory):
    quasi = cosim.run("surge_gen2", stop_time=40.0)
    flapping = cosim.run("surge_gen2", stop_time=40.0, use={"fins": "flapping"})
    return quasi.results, flapping.results


def _spectrum_peak(t, y, t_from):
    mask = t >= t_from
    x = y[mask] - y[mask].mean()
    frequencies = np.fft.rfftfreq(x.size, t[1] - t[0])
    return frequencies[np.argmax(np.abs(np.fft.rfft(x))[1:]) + 1]


def test_flapping_surge_speed_within_3_percent_with_the_stroke_ripple(surge_runs):
    quasi, flapping = surge_runs
    window = flapping["time"] >= 30.0
    u_quasi = quasi["vehicle.u"][window].mean()
    u_flapping = flapping["vehicle.u"][window].mean()
    assert u_flapping == pytest.approx(u_quasi, rel=0.03)
    # the ripple is there, at the gait frequency, in surge and in pitch
    assert np.ptp(flapping["vehicle.u"][window]) > 5 * np.ptp(quasi["vehicle.u"][window])
    assert _spectrum_peak(flapping["time"], flapping["vehicle.u"], 30.0) == pytest.approx(1.8, abs=0.1)
    assert _spectrum_peak(flapping["time"], flapping["vehicle.theta"], 30.0) == pytest.approx(1.8, abs=0.1)


# -- choosing variants -----------------------------------------------------------------
def test_parse_use_defaults_and_errors(tmp_path):
    choices = parse_use(["fins=flapping"])
    assert choices["fins"].name == "flapping" and choices["vehicle"].name == DEFAULT_VARIANTS["vehicle"]
    with pytest.raises(VariantError, match="no block 'wings'"):
        parse_use(["wings=flapping"])
    with pytest.raises(VariantError, match="no variant 'turbo'; fins variants: quasi_steady, flapping"):
        parse_use(["fins=turbo"])
    with pytest.raises(VariantError, match="not found"):
        parse_use([f"fins={tmp_path / 'missing.fmu'}"])


def test_build_with_a_variant_changes_only_the_component_source(tmp_path):
    ssp = build(tmp_path, use={"fins": "flapping"})
    system = load_system(ssp)
    template = parse_ssd(SSD_TEMPLATE)
    assert system.components["fins"].source == "resources/UuvFinsFlapping.fmu"
    assert system.connections == template.connections
    assert {n: c.connectors for n, c in system.components.items()} == \
        {n: c.connectors for n, c in template.components.items()}
    with zipfile.ZipFile(ssp) as archive:
        assert "resources/gen2_fins.ssv" in archive.namelist()  # the flapping parameters, bound


APART = ("environment", "guidance")  # varied one at a time, with the default blocks


def _combinations():
    """Every combination of the four blocks of Fig. 7 in still water with the set-point
    guidance, then each other environment and each other guidance with the default blocks
    (the water acts on the vehicle only through the current, tested in tests/test_environment.py;
    the guidance only through the controller's commands, tests/test_guidance*.py; a full
    product would be 6 times longer)."""
    blocks = [b for b in VARIANTS if b not in APART]
    combinations = [dict(zip(blocks, names), **{b: DEFAULT_VARIANTS[b] for b in APART})
                    for names in itertools.product(*(VARIANTS[b] for b in blocks))]
    return combinations + [dict(DEFAULT_VARIANTS, **{block: name}) for block in APART for name in VARIANTS[block]
                           if name != DEFAULT_VARIANTS[block]]


@pytest.mark.parametrize("use", _combinations(), ids=lambda u: "-".join(u.values()))
def test_every_combination_builds_and_runs_the_dive_and_the_turn(tmp_path, use):
    ssp = build(tmp_path, use=use)
    dive = cosim.run("dive", ssp=ssp, stop_time=4.0)
    turn = cosim.run("turn", ssp=ssp, stop_time=4.0)
    for result in (dive, turn):
        assert len(result.results) == 401
        assert all(np.all(np.isfinite(result.results[name])) for name in result.results.dtype.names)
    if use["guidance"] != DEFAULT_VARIANTS["guidance"]:  # its default mission, not the scenarios' set points
        assert dive.results["vehicle.x"][-1] > 0.2 and turn.results["vehicle.x"][-1] > 0.2  # on its way north
    elif use["controller"] == "paper":
        if use["vehicle"] != "planar":  # the planar vehicle keeps its depth by construction
            assert dive.results["vehicle.depth"][-1] > 0.03      # going down
        # turning; a 180 deg command is a tie between the two ways round, which sensor noise breaks
        assert abs(turn.results["vehicle.psi"][-1]) > math.radians(20)


# -- a user's FMU -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def mismatched_fmu(tmp_path_factory):
    """The FMU of tests/toys/user_bad_fins.py: fins with a unit, a causality and a variable wrong."""
    return build_toy("user_bad_fins", tmp_path_factory.mktemp("userfmu"))


def test_mismatched_user_fmu_is_refused_with_the_list_of_mismatches(tmp_path, mismatched_fmu):
    with pytest.raises(VariantError) as refused:
        build(tmp_path, use={"fins": str(mismatched_fmu)})
    message = str(refused.value)
    assert "does not fit the fins block's interface" in message
    assert "U: the FMU's variable is output, the SSD needs input" in message
    assert "X: the FMU's variable has unit None, the SSD needs N" in message
    assert "Y: the FMU has no such variable (the SSD needs output Real in N)" in message
    assert "Phi_bias_LF: the FMU has no such variable" in message
    mismatches = interface_mismatches(parse_ssd(SSD_TEMPLATE).components["fins"], mismatched_fmu)
    assert len(mismatches) == len(message.splitlines()) - 1  # one line per mismatch
    with pytest.raises(VariantError):
        cosim.run("dive", use={"fins": str(mismatched_fmu)}, stop_time=1.0)


def test_a_fitting_user_fmu_runs_unbound(tmp_path, built_fmus):
    mine = tmp_path / "MyFins.fmu"
    shutil.copy(built_fmus["fins"], mine)
    result = cosim.run("dive", use={"fins": str(mine)}, stop_time=5.0)
    reference = cosim.run("dive", stop_time=5.0)
    np.testing.assert_allclose(result.results["vehicle.depth"], reference.results["vehicle.depth"],
                               rtol=0, atol=1e-12)  # the same FMU on its Gen2 start values


# -- one name per variant ----------------------------------------------------------------

def test_a_variant_s_names_derive_from_its_one_name():
    full = VARIANTS["vehicle"]["6dof_full"]
    assert (full.slave_module, full.model_module, full.identifier, full.package_for(2), full.package_for(3)) == (
        "slave_6dof_full", "model_6dof_full", "UuvVehicle6dofFull", "uuv_cosim_vehicle_6dof_full",
        "uuv_cosim_vehicle_6dof_full_fmi3")
    assert full.slave_class().__name__ == "FullVehicleSlave"
    # a block's default variant is the block itself: the identifiers users' .ssp files name
    assert [VARIANTS[b][v].identifier for b, v in DEFAULT_VARIANTS.items()] == [
        "UuvVehicle", "UuvFins", "UuvSensors", "UuvController", "UuvEnvironment", "UuvGuidance"]
    assert VARIANTS["environment"]["gauss_markov"].identifier == "UuvEnvironmentGaussMarkov"


def test_every_parameter_file_gives_the_catalog_s_parameter_sets(monkeypatch):
    for variants in VARIANTS.values():
        for recipe in variants.values():
            assert recipe.specs() is recipe.slave_class().specs
    monkeypatch.setattr(cosim.catalog, "PARAMETER_SETS", ("gen2", "gen3"))
    with pytest.raises(ValueError, match=r"vehicle variant 6dof: the parameter files disagree with the "
                                         r"parameter sets gen2, gen3: m: values for gen2, gen1"):
        VARIANTS["vehicle"]["6dof"].specs()
