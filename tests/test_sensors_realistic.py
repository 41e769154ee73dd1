"""The realistic sensors variant: data-sheet parameters, valid FMU, seeded reproducible runs."""
import json
import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import cosim
from cosim.catalog import VARIANTS
from cosim.fmu.build import build_fmu
from fmus.sensors.model import SPECS as IDEAL_SPECS
from fmus.sensors.model_realistic import SPECS, RealisticSensors, load_overlay

RECIPE = VARIANTS["sensors"]["realistic"]
TRUTH = dict(p=0.3, q=-0.05, r=0.02, fx=0.1, fy=-0.2, fz=-9.81, psi=1.0, depth=0.2)
N = 20000


def differing(a, b):
    """The recorded columns of ``a`` and ``b`` that are not equal bit for bit."""
    assert a.dtype.names == b.dtype.names
    return [name for name in a.dtype.names if not np.array_equal(a[name], b[name])]


@pytest.fixture(scope="module")
def dive():
    return cosim.run("dive", use={"sensors": "realistic"}, stop_time=30)


@pytest.fixture(scope="module")
def realistic_ssp(tmp_path_factory):
    return cosim.build(tmp_path_factory.mktemp("realistic"), use={"sensors": "realistic"})


# -- parameters ---------------------------------------------------------------
def test_overlay_replaces_values_and_sources_only():
    assert list(SPECS) == list(IDEAL_SPECS)
    for name, spec in SPECS.items():
        ideal = IDEAL_SPECS[name]
        assert (spec.unit, spec.description, spec.type, spec.minimum) == \
               (ideal.unit, ideal.description, ideal.type, ideal.minimum)
        assert all(source and "ideal fidelity" not in source for source in spec.sources.values()), name
    assert SPECS["seed"].type == "Integer" and SPECS["seed"].default == 0
    assert SPECS["gyro_resolution"].default == pytest.approx(math.radians(1 / 14.375))
    assert SPECS["T_compass"].default == 0.2
    assert SPECS["depth_resolution"].default == pytest.approx(0.012869, rel=1e-4)


def test_overlay_unit_must_match(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"parameters": {"gyro_resolution": {
        "unit": "deg/s", "values": {"gen2": 0.07, "gen1": 0.07}, "sources": {"gen2": "x", "gen1": "x"}}}}))
    with pytest.raises(ValueError, match="gyro_resolution"):
        load_overlay(IDEAL_SPECS, path)


# -- the pure model -------------------------------------------------------------
def test_gyro_quantized_and_noise_matches_density():
    model = RealisticSensors()
    p = model.params
    readings = np.array([model.measure_gyro(np.array([TRUTH["p"], TRUTH["q"], TRUTH["r"]])) for _ in range(N)])
    steps = readings / p["gyro_resolution"]
    assert np.max(np.abs(steps - np.round(steps))) < 1e-9
    sigma = p["gyro_noise_density"] * math.sqrt(1 / (2 * p["T_gyro"]))
    assert np.std(readings[:, 0]) == pytest.approx(sigma, rel=0.1)
    assert np.mean(readings[:, 0]) == pytest.approx(TRUTH["p"] + p["gyro_bias"], abs=4 * sigma / math.sqrt(N))


@pytest.mark.parametrize("channel, resolution, measure", [
    ("accel", "accel_resolution", lambda m: m.measure_accel(np.array([0.1, -0.2, -9.81]))[0]),
    ("compass", "compass_resolution", lambda m: m.measure_heading(1.0)),
    ("depth", "depth_resolution", lambda m: m.measure_depth(0.2))])
def test_noise_std_from_density(channel, resolution, measure):
    model = RealisticSensors(**{resolution: 0.0})  # the noise alone, without the quantization
    values = np.array([measure(model) for _ in range(N)])
    sigma = model.params[f"{channel}_noise_density"] * math.sqrt(1 / (2 * model.params[f"T_{channel}"]))
    assert sigma > 0
    assert np.std(values) == pytest.approx(sigma, rel=0.1)


def test_noise_is_white_independent_per_channel_and_seeded():
    """The Mersenne Twister streams: no correlation between successive samples or between
    channels (within 4 standard errors of N samples), the same seed the same sequence."""
    def gyro_and_accel(seed, count):
        model = RealisticSensors(seed=seed, gyro_resolution=0.0, accel_resolution=0.0)
        return np.array([model.measure_gyro((0.0, 0.0, 0.0)) + model.measure_accel((0.0, 0.0, 0.0))
                         for _ in range(count)])
    samples = gyro_and_accel(7, N)
    noise = (samples - samples.mean(axis=0)) / samples.std(axis=0)
    bound = 4.0 / math.sqrt(N)
    assert abs(np.mean(noise[1:, 0] * noise[:-1, 0])) < bound                    # white in time
    correlation = noise.T @ noise / N
    assert np.max(np.abs(correlation - np.eye(6))) < bound                        # independent axes, channels
    assert np.array_equal(gyro_and_accel(7, 100), samples[:100])                  # same seed, same sequence
    assert not np.any(gyro_and_accel(8, 100) == samples[:100])                    # another seed, another


def test_heading_in_range_and_on_its_own_period():
    model = RealisticSensors()
    headings = [model.measure_heading(psi) for psi in np.linspace(-1e-3, 2 * math.pi + 1e-3, 5001)]
    assert min(headings) >= 0.0 and max(headings) < 2 * math.pi
    model = RealisticSensors()
    held = [model.sample(k * 0.01, TRUTH)["heading"] for k in range(200)]
    changes = [k for k in range(1, 200) if held[k] != held[k - 1]]
    assert changes and all(k % 20 == 0 for k in changes)  # T_compass = 0.2 s


# -- the FMU and runs ---------------------------------------------------------
def test_fmu_validates_with_data_sheet_start_values(tmp_path):
    path = build_fmu(RECIPE, tmp_path)
    assert validate_fmu(str(path)) == []
    starts = {v.name: v.start for v in read_model_description(str(path)).modelVariables}
    assert float(starts["depth_resolution"]) == SPECS["depth_resolution"].default
    assert int(starts["seed"]) == 0


def test_dive_completes_with_realistic_sensors(dive):
    t, depth = dive.results["time"], dive.results["vehicle.depth"]
    late = (t >= 25) & (t <= 30)
    assert np.max(np.abs(depth[late] - 0.4)) < 0.03
    assert math.isfinite(dive.metrics["dive: time to 90 % of z_com"])


def test_depth_on_adc_grid(dive):
    steps = dive.results["sensors.depth_m"] / SPECS["depth_resolution"].default
    assert np.max(np.abs(steps - np.round(steps))) < 1e-9
    assert len(np.unique(np.round(steps))) >= 5


def test_same_seed_same_run_other_seed_differs(dive, realistic_ssp):
    again = cosim.run("dive", ssp=realistic_ssp, stop_time=30)
    assert differing(dive.results, again.results) == []
    other = cosim.run("dive", ssp=realistic_ssp, stop_time=30, overrides={"sensors.seed": 7})
    assert {"sensors.gyro_p", "sensors.depth_m", "vehicle.depth"} <= set(differing(dive.results, other.results))


def test_turn_completes_either_way(realistic_ssp):
    # a 180 deg command is ambiguous under compass noise: the heading error wraps to +-pi,
    # so the sign of the noise at the command picks the direction (seed 0 turns to -180 deg)
    turn = cosim.run("turn", ssp=realistic_ssp)
    assert abs(turn.results["vehicle.psi"][-1]) > math.radians(150)


# -- the compass's hard iron, signed --------------------------------------------------------
def signed_heading_error(sensors, psi):
    """Measured minus true heading, wrapped to (-pi, pi]."""
    error = sensors.measure_heading(psi) - psi
    return math.atan2(math.sin(error), math.cos(error))


@pytest.mark.parametrize("b", [0.1, math.sin(math.radians(16.0)), 0.429])
def test_hard_iron_heading_error_has_its_closed_form_sign_and_peak(b):
    """A hard-iron offset b (in units of the horizontal field) along the body x axis: the field
    reads (cos psi + b, -sin psi), so at psi = 90 deg the heading is 90 deg - atan(b), and the
    error is largest, -asin(b), where the field's x component vanishes, cos psi = -b."""
    sensors = RealisticSensors(compass_hard_iron_x=b, compass_noise_density=0.0, compass_resolution=0.0)
    assert sensors.measure_heading(math.pi / 2) == pytest.approx(math.pi / 2 - math.atan(b), abs=1e-12)
    assert signed_heading_error(sensors, math.pi / 2) < 0
    worst = math.acos(-b)      # in (90 deg, 180 deg)
    assert signed_heading_error(sensors, worst) == pytest.approx(-math.asin(b), abs=1e-12)
    turn = [2 * math.pi * i / 20000 for i in range(20000)]
    errors = [signed_heading_error(sensors, psi) for psi in turn]
    assert max(abs(e) for e in errors) == pytest.approx(math.asin(b), abs=1e-6)
    # mirrored: the other side of the turn errs the other way by as much
    assert signed_heading_error(sensors, -worst) == pytest.approx(math.asin(b), abs=1e-12)


def test_the_realistic_json_claim_for_16_degrees():
    """parameters_realistic.json: b = sin(16 deg) = 0.276 peaks at 16 deg, a mean |error| of 10.1 deg."""
    b = math.sin(math.radians(16.0))
    sensors = RealisticSensors(compass_hard_iron_x=b, compass_noise_density=0.0, compass_resolution=0.0)
    errors = [abs(signed_heading_error(sensors, 2 * math.pi * i / 20000)) for i in range(20000)]
    assert math.degrees(max(errors)) == pytest.approx(16.0, abs=1e-4)
    assert math.degrees(sum(errors) / len(errors)) == pytest.approx(10.1, abs=0.05)
