"""The environment block: the water current, in the SSD and by physics.

The Gauss-Markov statistics are checked against the closed form of the
process on a long seeded run; the constant current against Galilean
invariance of the whole closed loop through the FMUs; the vertical current
against the closed-form offset of the proportional depth law (7).
"""
import math

import numpy as np
import pytest

import cosim
from cosim.catalog import DEFAULT_VARIANTS, VARIANTS
from cosim.system.ssd import SSD_TEMPLATE, parse_ssd
from fmus.environment.model import Current
from fmus.environment.model_constant import ConstantCurrent
from fmus.environment.model_gauss_markov import GaussMarkovCurrent
from fmus.fins.model import QuasiSteadyFins
from fmus.vehicle.model import Vehicle


def series(current, period, n):
    """Samples (n, 3) of a current model at t = 0, period, ..., (n - 1) period."""
    values = np.empty((n, 3))
    for k in range(n):
        current.advance_to(k * period)
        values[k] = current.velocity()
    return values


# -- the process --------------------------------------------------------------------------
def test_still_water_is_exact_zeros_at_every_step():
    water = Current()
    assert DEFAULT_VARIANTS["environment"] == "still_water"
    for t in np.arange(0.0, 50.0, 0.37):
        water.advance_to(t)
        assert water.velocity() == [0.0, 0.0, 0.0]


def test_constant_current_is_its_mean_at_every_step():
    water = ConstantCurrent()
    assert water.params["mean_N"] == 0.2 and all(water.params[f"sigma_{a}"] == 0.0 for a in "NED")
    for t in np.arange(0.0, 50.0, 0.37):
        water.advance_to(t)
        assert water.velocity() == [0.2, 0.0, 0.0]


def test_gauss_markov_variance_and_correlation_time_match_the_closed_form():
    """Stationary variance sigma^2, autocorrelation exp(-s / tau_c): from 200 000
    samples of a seeded run (2 000 correlation times, so the estimates have a relative
    standard error near 2 % for the variance and 1 % for tau_c)."""
    sigma, tau, period, n = np.array([0.05, 0.03, 0.01]), 1.0, 0.1, 200_000
    water = Current(sigma_N=sigma[0], sigma_E=sigma[1], sigma_D=sigma[2], tau_c=tau, T_sample=period,
                    mean_N=0.1, seed=3)
    x = series(water, period, n) - np.array([0.1, 0.0, 0.0])
    # the mean of a correlated series: standard error sigma sqrt(2 tau / duration)
    assert np.all(np.abs(x.mean(axis=0)) <= 4 * sigma * math.sqrt(2 * tau / (n * period)))
    np.testing.assert_allclose(x.std(axis=0), sigma, rtol=0.05)
    for axis in range(3):
        y = x[:, axis]
        lag1 = np.corrcoef(y[:-1], y[1:])[0, 1]
        assert -period / math.log(lag1) == pytest.approx(tau, rel=0.04)        # the correlation time
        lag = int(round(tau / period))
        assert np.corrcoef(y[:-lag], y[lag:])[0, 1] == pytest.approx(math.exp(-1.0), abs=0.04)
    # the axes draw from independent streams
    assert abs(np.corrcoef(x[:, 0], x[:, 1])[0, 1]) < 0.05


@pytest.mark.parametrize("samples_per_tau", [1.0, 0.5])
def test_gauss_markov_is_exact_at_a_sample_period_as_long_as_tau(samples_per_tau):
    """Sampled at T = tau (or 2 tau), the exact discretisation keeps the variance sigma^2 and
    correlates successive samples by exp(-T / tau) = 1/e (1/e^2); a first-order (Euler) update
    x + T (-x / tau) + ... would give a correlation 1 - T / tau = 0 (or -1) and not sigma^2.
    50 000 samples: standard errors about 0.005 on the correlation and 0.8 % on the variance."""
    sigma, tau, n = 0.05, 2.0, 50_000
    period = tau / samples_per_tau
    water = Current(sigma_N=sigma, sigma_E=sigma, sigma_D=sigma, tau_c=tau, T_sample=period, seed=11)
    x = series(water, period, n)
    exact = math.exp(-period / tau)
    for y in x.T:
        assert y.var() == pytest.approx(sigma ** 2, rel=0.04)
        assert np.corrcoef(y[:-1], y[1:])[0, 1] == pytest.approx(exact, abs=0.025)
        # the innovation: what the last sample does not predict has variance sigma^2 (1 - r^2)
        assert (y[1:] - exact * y[:-1]).var() == pytest.approx(sigma ** 2 * (1 - exact ** 2), rel=0.04)


def test_gauss_markov_starts_stationary():
    """x_0 ~ N(0, sigma^2): across seeds the first sample has the stationary spread."""
    first = np.array([GaussMarkovCurrent(seed=seed).velocity() for seed in range(2000)])
    sigma = np.array([0.05, 0.05, 0.005])
    np.testing.assert_allclose(first.std(axis=0), sigma, rtol=0.1)
    assert np.all(np.abs(first.mean(axis=0) - [0.1, 0.0, 0.0]) <= 4 * sigma / math.sqrt(2000))


def test_same_seed_same_current_at_any_step():
    """Every sample instant is drawn whatever the step, so a run with a 0.01 s or a 0.3 s step
    sees the same current at the times both reach; another seed gives another current."""
    times = np.arange(0.0, 30.0 + 1e-9, 0.3)
    fine, coarse = GaussMarkovCurrent(seed=5), GaussMarkovCurrent(seed=5)
    at_fine = {}
    for k in range(3001):
        fine.advance_to(k * 0.01)
        at_fine[round(k * 0.01, 6)] = fine.velocity()
    for t in times:
        coarse.advance_to(t)
        assert coarse.velocity() == at_fine[round(t, 6)]
    other = GaussMarkovCurrent(seed=6)
    other.advance_to(30.0)
    assert other.velocity() != coarse.velocity()


def test_bad_parameters_are_refused_by_name():
    with pytest.raises(ValueError, match=r"parameter tau_c = 0\.0 s is out of range: it must be > 0 s"):
        Current(tau_c=0.0)
    with pytest.raises(ValueError, match=r"parameter sigma_E = -0\.1 m/s is out of range: it must be >= 0 m/s"):
        Current(sigma_E=-0.1)


# -- in the system --------------------------------------------------------------------------
def test_the_ssd_connects_the_environment_to_the_vehicle_current_inputs():
    system = parse_ssd(SSD_TEMPLATE)
    environment = system.components["environment"]
    assert [(c.name, c.kind, c.unit) for c in environment.connectors.values()] == \
        [(f"current_{a}", "output", "m/s") for a in "NED"]
    vehicle = system.components["vehicle"]
    for axis in "NED":
        assert (vehicle.connectors[f"current_{axis}"].kind, vehicle.connectors[f"current_{axis}"].unit) == \
            ("input", "m/s")
    driven = {(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in system.connections
              if c.start_element == "environment"}
    assert driven == {("environment", f"current_{a}", "vehicle", f"current_{a}") for a in "NED"}
    assert set(VARIANTS["environment"]) == {"still_water", "constant", "gauss_markov"}


def test_a_schedule_cannot_set_the_current_inputs_any_more(tmp_path):
    path = tmp_path / "old_style.toml"
    path.write_text('stop_time = 1.0\n[[schedule]]\ntime = 0.5\nset = "vehicle.current_N"\nvalue = 0.1\n',
                    encoding="utf-8")
    with pytest.raises(cosim.ScenarioError, match=r"vehicle\.current_N, which a connection already drives"):
        cosim.run(str(path), write_files=False)


@pytest.fixture(scope="module")
def dive_in_still_water():
    return cosim.run("dive", stop_time=20.0, overrides={"vehicle.u0": 0.2}).results


def test_constant_current_is_galilean_invariant_through_the_fmus(dive_in_still_water):
    """A constant uniform current is an inertial frame moving with the water: the closed-loop
    dive of a vehicle started at 0.2 m/s in still water and of one started at 0.2 m/s relative
    to a 0.2 m/s current (0.4 m/s over the ground) are the same relative to the water, shifted
    by c t over the ground.
    The two integrate different coordinates, so they agree to RK4's round-off, not bit for bit."""
    flowing = cosim.run("dive", stop_time=20.0, use={"environment": "constant"},
                        overrides={"vehicle.u0": 0.4, "environment.mean_N": 0.2}).results
    still = dive_in_still_water
    t = still["time"]
    np.testing.assert_allclose(flowing["environment.current_N"], 0.2, rtol=0, atol=0)
    np.testing.assert_allclose(flowing["vehicle.depth"], still["vehicle.depth"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(flowing["vehicle.u_r"], still["vehicle.u_r"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(flowing["vehicle.x"] - 0.2 * t, still["vehicle.x"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(flowing["vehicle.theta"], still["vehicle.theta"], rtol=0, atol=1e-9)
    assert still["vehicle.depth"][-1] > 0.3 and still["vehicle.x"][-1] > 0.5    # it dived and moved


def test_vertical_current_offsets_the_proportional_depth_law_by_the_closed_form(tmp_path):
    """The P law (7) holds depth in a steady downward current c_D only with a standing error e:
    the water flowing down past the hull (w_r = -c_D, the vehicle still over the ground) drags
    it down with -(Zw c_D + Zww c_D^2), which the fins' upward lift 4 |k_lift| K_z e carries
    when the vehicle sits e below the commanded depth."""
    c = 0.005
    path = tmp_path / "hold.toml"   # the dive without its resurfacing, long enough to settle
    path.write_text('stop_time = 60.0\n[record]\nvariables = ["vehicle.depth"]\n', encoding="utf-8")
    result = cosim.run(str(path), use={"environment": "constant"}, write_files=False,
                       overrides={"environment.mean_N": 0.0, "environment.mean_D": c}).results
    vehicle, fins = Vehicle().params, QuasiSteadyFins().params
    K_z = 300.0  # deg/m, the Gen2 set (paper's 3 deg/cm)
    damping = -(vehicle["Zw"] * c + vehicle["Zww"] * c * c)       # N, the water's downward drag
    error = damping / (4 * abs(fins["k_lift"]) * K_z)             # m below the commanded depth
    window = result["time"] >= 50.0     # the approach to the offset has a time constant near 5 s
    assert error == pytest.approx(0.0229, abs=1e-4)               # 2.3 cm
    np.testing.assert_allclose(result["vehicle.depth"][window], 0.4 + error, rtol=0, atol=2e-5)


def test_tunable_mean_changes_the_current_from_its_communication_point(tmp_path):
    path = tmp_path / "gust.toml"
    path.write_text('stop_time = 2.0\n[[schedule]]\ntime = 1.0\nset = "environment.mean_E"\nvalue = 0.3\n'
                    '[record]\nvariables = ["environment.current_E", "vehicle.v"]\n', encoding="utf-8")
    results = cosim.run(str(path), write_files=False).results
    t, current = results["time"], results["environment.current_E"]
    # set at the communication point t = 1 s (after its row was recorded): the step from 1 s on has it
    assert np.all(current[t <= 1.0 + 1e-9] == 0.0) and np.all(current[t > 1.0 + 1e-9] == 0.3)
    assert results["vehicle.v"][-1] > 0.01      # the water drags the vehicle east


def test_current_hold_scenario_holds_depth_and_heading_and_drifts_with_the_water():
    result = cosim.run("current_hold", write_files=False)
    m = result.metrics
    assert m["depth: largest error 30-120 s"] < 6.0                      # cm
    assert 0.5 < m["heading: largest error 0-120 s"] < 10.0              # deg: the Munk moment acts, the law holds
    # no position feedback: the vehicle drifts with the water, near the current's mean
    assert m["drift towards north 30-120 s"] == pytest.approx(m["mean current towards north 30-120 s"], abs=0.03)
    assert np.std(result.results["environment.current_E"]) > 0.01         # the current does fluctuate
