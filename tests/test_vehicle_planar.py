"""The planar vehicle is the 6-DOF vehicle wherever the motion stays in the horizontal plane."""
import numpy as np
import pytest

import cosim
from fmus.vehicle.model import Vehicle
from fmus.vehicle.model_planar import PlanarVehicle


@pytest.mark.parametrize("munk_factor", [0.0, 0.4, 1.0])
@pytest.mark.parametrize("current", [(0.0, 0.0, 0.0), (0.25, -0.15, 0.0)])
def test_planar_equations_are_the_6dof_equations_in_the_plane(munk_factor, current):
    full, planar = Vehicle(munk_factor=munk_factor), PlanarVehicle(munk_factor=munk_factor)
    rng = np.random.default_rng(5)
    for _ in range(30):
        x = [rng.normal(), rng.normal(), 0.3, 0.0, 0.0, rng.normal(),
             rng.normal(), rng.normal(), 0.0, 0.0, 0.0, rng.normal()]
        tau = [rng.normal(), rng.normal(), 0.0, 0.0, 0.0, rng.normal()]
        np.testing.assert_allclose(planar._rhs(x, tau, current), full._rhs(x, tau, current),
                                   rtol=1e-12, atol=1e-12)


def test_planar_trajectory_equals_the_6dof_trajectory():
    full, planar = Vehicle(munk_factor=1.0, h_max=0.005), PlanarVehicle(munk_factor=1.0, h_max=0.005)
    tau, current = [0.3, 0.1, 0.0, 0.0, 0.0, 0.2], [0.2, -0.1, 0.0]
    for _ in range(2000):  # 20 s of turning in a current
        full.step(0.01, tau, current)
        planar.step(0.01, tau, current)
    np.testing.assert_allclose(planar.eta, full.eta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(planar.nu, full.nu, rtol=0, atol=1e-12)
    assert np.max(np.abs(np.array(full.nu)[[2, 3, 4]])) < 1e-12  # the 6-DOF motion did stay in the plane (round-off)


def test_planar_default_substep_is_accurate():
    coarse, fine = PlanarVehicle(), PlanarVehicle(h_max=0.001)
    tau = [1.0, 0.0, 0.0, 0.0, 0.0, 0.3]
    for _ in range(1000):
        coarse.step(0.01, tau)
        fine.step(0.01, tau)
    np.testing.assert_allclose(coarse.nu, fine.nu, rtol=0, atol=1e-9)


@pytest.mark.parametrize("overrides, named", [
    ({"zg": 0.01}, "zg = 0.01"), ({"xb": 0.02}, "xb = 0.02"),
    ({"m": 16.0}, "W = "), ({"phi0": 0.1}, "phi0 = 0.1"), ({"w0": 0.05}, "w0 = 0.05"),
])
def test_parameters_that_break_the_reduction_are_refused(overrides, named):
    with pytest.raises(ValueError, match="planar reduction is exact only") as refused:
        PlanarVehicle(**overrides)
    assert named in str(refused.value)


def test_planar_fmu_reproduces_the_open_loop_yaw_test():
    full = cosim.run("yaw_gen2")
    planar = cosim.run("yaw_gen2", use={"vehicle": "planar"})
    assert planar.metrics["steady yaw rate"] == pytest.approx(full.metrics["steady yaw rate"], rel=1e-6)
    np.testing.assert_allclose(planar.results["vehicle.psi"], full.results["vehicle.psi"], rtol=0, atol=1e-8)
    assert np.all(planar.results["vehicle.depth"] == 0.0)
