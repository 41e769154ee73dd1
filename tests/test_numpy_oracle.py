"""The standard-library block models against the numpy models they replace.

``tests/oracles/numpy_models`` holds the models as they computed on numpy; on random
states, inputs and parameters every deterministic result of ``fmus/`` must equal
theirs to 1e-12 (relative to the size of the vector compared). Seeded noise is not
compared: its generator changed (numpy PCG64 to random.Random), its statistics are
tested in tests/test_sensors_realistic.py and tests/test_environment.py.
"""
import math

import numpy as np
import pytest
from oracles.numpy_models.common import marine as numpy_marine
from oracles.numpy_models.controller import model as numpy_controller
from oracles.numpy_models.controller import model_gait as numpy_gait
from oracles.numpy_models.environment import model as numpy_environment
from oracles.numpy_models.fins import model as numpy_fins
from oracles.numpy_models.fins import model_flapping as numpy_flapping
from oracles.numpy_models.sensors import model as numpy_sensors
from oracles.numpy_models.vehicle import model as numpy_vehicle
from oracles.numpy_models.vehicle import model_6dof_full as numpy_full
from oracles.numpy_models.vehicle import model_planar as numpy_planar

from fmus.common import marine
from fmus.controller import model as controller
from fmus.controller import model_gait as gait
from fmus.environment import model as environment
from fmus.fins import model as fins
from fmus.fins import model_flapping as flapping
from fmus.sensors import model as sensors
from fmus.vehicle import model as vehicle
from fmus.vehicle import model_6dof_full as full
from fmus.vehicle import model_planar as planar

RTOL = 1e-12
TRIALS = 200


def same(new, old):
    """new equals the oracle's old to RTOL of old's largest entry (and has its shape)."""
    old = np.asarray(old, dtype=float)
    new = np.asarray(new, dtype=float)
    assert new.shape == old.shape
    scale = max(1e-300, float(np.max(np.abs(old)))) if old.size else 1.0
    np.testing.assert_allclose(new, old, rtol=0, atol=RTOL * scale)


def random_state(rng):
    """eta (pitch kept off +-90 deg), nu: a generic 6-DOF state."""
    eta = np.concatenate([rng.normal(0.0, 5.0, 3), rng.uniform(-math.pi, math.pi, 1),
                          rng.uniform(-1.3, 1.3, 1), rng.uniform(-4.0, 4.0, 1)])
    nu = np.concatenate([rng.normal(0.0, 0.5, 3), rng.normal(0.0, 1.0, 3)])
    return eta, nu


# the vehicle variants, each with overrides that reach every branch of its equations
VEHICLES = {
    "default": (vehicle.Vehicle, numpy_vehicle.Vehicle, {}),
    "offset_cg_munk": (vehicle.Vehicle, numpy_vehicle.Vehicle,
                       {"xg": 0.02, "yg": -0.01, "zg": 0.015, "xb": -0.01, "yb": 0.005,
                        "munk_factor": 0.7, "Kpdot": -0.01}),
    "gen1": (vehicle.Vehicle, numpy_vehicle.Vehicle, {"parameter_set": "gen1"}),
    "6dof_full": (full.FullVehicle, numpy_full.FullVehicle, {}),
    "6dof_full_offset": (full.FullVehicle, numpy_full.FullVehicle, {"xg": 0.01, "zg": 0.02}),
}


@pytest.mark.parametrize("name", list(VEHICLES))
def test_vehicle_equations_match_the_numpy_model(name):
    new_class, old_class, overrides = VEHICLES[name]
    new, old = new_class(**overrides), old_class(**overrides)
    for matrix in ("M_RB", "M_A", "M", "M_inv"):
        same(getattr(new, matrix), getattr(old, matrix))
    same(new.D_linear, old.D_linear)
    same(new.D_quadratic, old.D_quadratic)
    rng = np.random.default_rng(list(VEHICLES).index(name))
    for trial in range(TRIALS):
        eta, nu = random_state(rng)
        tau = rng.normal(0.0, 3.0, 6)
        current = rng.normal(0.0, 0.3, 3) if trial % 2 else np.zeros(3)
        x = list(eta) + list(nu)
        same(new._rhs(x, list(tau), list(current)), old._rhs(x, list(tau), list(current)))
        same(new.accelerations(eta, nu, tau, current), old.accelerations(eta, nu, tau, current))
        same(new.derivatives(np.concatenate([eta, nu]), tau, current),
             old.derivatives(np.concatenate([eta, nu]), tau, current))
        same(new.damping(nu), old.damping(nu))
        new.eta, new.nu, old.eta, old.nu = eta, nu, eta.copy(), nu.copy()  # any sequence will do
        new_out, old_out = new.outputs(tau, current), old.outputs(tau, current)
        assert new_out.keys() == old_out.keys()
        same(list(new_out.values()), list(old_out.values()))
        same(new.kinetic_energy(), old.kinetic_energy())


@pytest.mark.parametrize("name", list(VEHICLES))
def test_vehicle_trajectory_matches_the_numpy_model(name):
    """10 s of RK4 steps under changing random forces and currents."""
    new_class, old_class, overrides = VEHICLES[name]
    new, old = new_class(**overrides), old_class(**overrides)
    rng = np.random.default_rng(5)
    eta, nu = random_state(rng)
    eta[4] = 0.3
    new.eta, new.nu, old.eta, old.nu = eta, nu, eta.copy(), nu.copy()  # any sequence will do
    for k in range(1000):
        tau, current = rng.normal(0.0, 2.0, 6), rng.normal(0.0, 0.2, 3)
        new.step(0.01, tau, current, t=0.01 * k)
        old.step(0.01, tau, current, t=0.01 * k)
    same(list(new.eta) + list(new.nu), np.concatenate([old.eta, old.nu]))


def test_planar_vehicle_matches_the_numpy_model():
    new, old = planar.PlanarVehicle(munk_factor=0.5), numpy_planar.PlanarVehicle(munk_factor=0.5)
    rng = np.random.default_rng(11)
    for _ in range(TRIALS):
        eta, nu = random_state(rng)
        tau, current = rng.normal(0.0, 3.0, 6), rng.normal(0.0, 0.3, 3)
        same(new.accelerations(eta, nu, tau, current), old.accelerations(eta, nu, tau, current))
        same(new.derivatives(np.concatenate([eta, nu]), tau, current),
             old.derivatives(np.concatenate([eta, nu]), tau, current))
    for k in range(500):
        tau, current = rng.normal(0.0, 2.0, 6), rng.normal(0.0, 0.2, 3)
        new.step(0.02, tau, current)
        old.step(0.02, tau, current)
    same(list(new.eta) + list(new.nu), np.concatenate([old.eta, old.nu]))


def test_full_vehicle_strips_match_numpys_gauss_legendre():
    new, old = full.FullVehicle(), numpy_full.FullVehicle()
    same(new.strips, old.strips)
    for n in (1, 2, 5, 10, 20):
        same(full.gauss_legendre(n), np.polynomial.legendre.leggauss(n))


def test_marine_helpers_match_numpy():
    rng = np.random.default_rng(3)
    for _ in range(TRIALS):
        a, b = rng.normal(size=3), rng.normal(size=3)
        phi, theta, psi = rng.uniform(-1.5, 1.5, 3)
        same(marine.skew(a), numpy_marine.skew(a))
        same(marine.cross(a, b), numpy_marine.cross(a, b))
        same(marine.rotation_body_to_ned(phi, theta, psi), numpy_marine.rotation_body_to_ned(phi, theta, psi))
        same(marine.euler_rate_matrix(phi, theta), numpy_marine.euler_rate_matrix(phi, theta))
        same(marine.gravity_in_body(phi, theta, 9.81), numpy_marine.gravity_in_body(phi, theta, 9.81))
        inertia = np.diag(rng.uniform(0.1, 2.0, 3))
        M = numpy_marine.rigid_body_mass_matrix(15.0, inertia, a * 0.1) + np.diag(rng.uniform(0.5, 5.0, 6))
        same(marine.rigid_body_mass_matrix(15.0, inertia, a * 0.1),
             numpy_marine.rigid_body_mass_matrix(15.0, inertia, a * 0.1))
        nu = rng.normal(size=6)
        same(marine.coriolis_from_mass_matrix(M, nu), numpy_marine.coriolis_from_mass_matrix(M, nu))
        same(marine.coriolis_force(M, nu, 0.3), numpy_marine.coriolis_force(M, nu, 0.3))
        eta = np.concatenate([rng.normal(size=3), [phi, theta, psi]])
        same(marine.restoring_forces(eta, 150.0, 151.0, a, b), numpy_marine.restoring_forces(eta, 150.0, 151.0, a, b))
        same(marine.inverse(M), np.linalg.inv(M))
    with pytest.raises(marine.GimbalLockError, match="too close to"):
        marine.euler_rate_matrix(0.0, math.pi / 2)
    with pytest.raises(ValueError, match="singular"):
        marine.inverse(((1.0, 2.0), (2.0, 4.0)))


def random_commands(rng):
    """Fin commands, some beyond the hardware's range (they saturate)."""
    return list(rng.uniform(-70.0, 70.0, 4)), list(rng.uniform(-0.3, 1.3, 4)), float(rng.uniform(-0.2, 0.6))


@pytest.mark.parametrize("parameter_set", ["gen2", "gen1"])
def test_fins_match_the_numpy_model(parameter_set):
    new, old = flapping.FlappingFins(parameter_set), numpy_flapping.FlappingFins(parameter_set)
    rng = np.random.default_rng(8)
    for _ in range(TRIALS):
        phi, kappa, U = random_commands(rng)
        for a, b in zip(new.fin_forces(phi, kappa, U), old.fin_forces(phi, kappa, U)):
            same(a, b)
        same(new.body_forces(*new.fin_forces(phi, kappa, U)), old.body_forces(*old.fin_forces(phi, kappa, U)))
        same(list(new.outputs(phi, kappa, U).values()), list(old.outputs(phi, kappa, U).values()))
        t0, h = float(rng.uniform(0.0, 100.0)), float(rng.choice([0.0, 0.001, 0.01, 0.37]))
        same(list(new.outputs_over(phi, kappa, U, t0, h).values()),
             list(old.outputs_over(phi, kappa, U, t0, h).values()))
        same(new.still_water_thrust(kappa[0]), old.still_water_thrust(kappa[0]))


def test_thrust_law_roots_match_numpys():
    rng = np.random.default_rng(9)
    checked = 0
    for _ in range(TRIALS):
        coefficients = fins.thrust_law_coefficients(-rng.uniform(0.1, 1.0), rng.uniform(0.1, 1.0),
                                                    rng.uniform(0.2, 0.8), rng.uniform(1.0, 3.0))
        try:
            old = numpy_fins.zero_thrust_curvature(*coefficients)
        except ValueError:
            with pytest.raises(ValueError, match="no zero-thrust curvature"):
                fins.zero_thrust_curvature(*coefficients)
            continue
        same(fins.zero_thrust_curvature(*coefficients), old)
        checked += 1
    assert checked > TRIALS // 2
    same(fins.zero_thrust_curvature(-0.5, 1.0, 0.0), 0.5)   # linear law


def sensor_truth(rng):
    return {"p": rng.normal(), "q": rng.normal(), "r": rng.normal(), "fx": rng.normal(0, 5),
            "fy": rng.normal(0, 5), "fz": rng.normal(-9.81, 5), "psi": rng.uniform(-7, 7),
            "depth": rng.uniform(-0.1, 5.0)}


def test_noise_free_sensors_match_the_numpy_model():
    """Bias, resolution, range, hard iron and sample and hold, every noise density 0."""
    overrides = {"gyro_bias": 0.01, "gyro_resolution": 0.0012, "gyro_range": 2.0, "accel_bias": -0.05,
                 "accel_resolution": 0.04, "accel_range": 15.0, "compass_hard_iron_x": 0.1,
                 "compass_hard_iron_y": -0.05, "compass_resolution": 0.0017, "depth_resolution": 0.005,
                 "T_gyro": 0.01, "T_accel": 0.02, "T_compass": 0.05, "T_depth": 0.03}
    new, old = sensors.Sensors(**overrides), numpy_sensors.Sensors(**overrides)
    rng = np.random.default_rng(12)
    for k in range(TRIALS):
        truth = sensor_truth(rng)
        assert new.sample(0.01 * k, truth) == old.sample(0.01 * k, truth)


def test_controllers_match_the_numpy_model():
    rng = np.random.default_rng(13)
    for open_loop in (False, True):
        new = controller.Controller(open_loop=open_loop, u_com=0.2, psi_com=1.0)
        old = numpy_controller.Controller(open_loop=open_loop, u_com=0.2, psi_com=1.0)
        for k in range(TRIALS):
            u = {"depth": rng.uniform(-1, 3), "roll": rng.normal(0, 0.3), "pitch": rng.normal(0, 0.3),
                 "heading": rng.uniform(0, 2 * math.pi), "p": rng.normal(), "q": rng.normal(), "r": rng.normal(),
                 **{f"Phi_cmd_{f}": rng.uniform(-70, 70) for f in controller.FIN_NAMES},
                 **{f"kappa_cmd_{f}": rng.uniform(-0.3, 1.3) for f in controller.FIN_NAMES}}
            assert new.sample(0.005 * k, u) == old.sample(0.005 * k, u)
    schedule = "0: all.kappa=0.18; 0.3: LF.kappa=0.4 RB.Phi=30 ramp 0.5; 1: all.Phi=-45 ramp 0.2"
    new, old = gait.GaitController(gait=schedule), numpy_gait.GaitController(gait=schedule)
    for k in range(300):
        assert new.sample(0.01 * k, {}) == old.sample(0.01 * k, {})


def test_noise_free_current_matches_the_numpy_model():
    overrides = {"mean_N": 0.3, "mean_E": -0.1, "mean_D": 0.02}
    new, old = environment.Current(**overrides), numpy_environment.Current(**overrides)
    for k in range(100):
        new.advance_to(0.37 * k)
        old.advance_to(0.37 * k)
        assert new.outputs() == old.outputs()
