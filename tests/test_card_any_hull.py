"""The model card's hull sections render for any valid hull, down to a sphere (k1 = k2: no Munk
moment, nothing to divide by), and Lamb's factors have the sphere's limit."""
import pytest

from cosim.reports.card_numbers import NOT_DEFINED, full_vehicle_numbers
from cosim.reports.derivation import Hull
from cosim.reports.modelcard import PROSE_DIR
from fmus.vehicle.model_6dof_full import FullVehicle


def vehicle_with_hull(length, diameter):
    """The full vehicle on a spheroid hull of this length and diameter, with Lamb's added mass."""
    hull = Hull(L=length, D=diameter, rho=1000.0)
    k1, k2, k_rotational = hull.lamb_coefficients()
    mass = hull.rho * hull.volume
    inertia = 0.2 * mass * (hull.a ** 2 + hull.b ** 2)
    return FullVehicle(L_hull=length, D_hull=diameter, Xudot=-k1 * mass, Yvdot=-k2 * mass, Zwdot=-k2 * mass,
                       Mqdot=-k_rotational * inertia, Nrdot=-k_rotational * inertia, x_hull_lift=-0.2 * length)


def render(full):
    numbers = full_vehicle_numbers(full=full)
    return [(PROSE_DIR / f"{name}.md").read_text(encoding="utf-8").format(**numbers)
            for name in ("full_vehicle", "stability")], numbers


def test_lambs_factors_reach_the_spheres_continuously():
    """A sphere's added mass is half the displaced mass in every direction and it has no
    rotational added inertia; approaching it the closed form and its series agree."""
    assert Hull(L=0.3, D=0.3, rho=1000.0).lamb_coefficients() == (0.5, 0.5, 0.0)
    closed = Hull(L=1.0, D=0.99994, rho=1000.0).lamb_coefficients()     # e^2 = 1.2e-4: closed form
    series = Hull(L=1.0, D=0.999951, rho=1000.0).lamb_coefficients()    # e^2 = 0.98e-4: series
    for a, b in zip(closed, series):
        assert a == pytest.approx(b, abs=2e-5)
    assert closed[0] < 0.5 < closed[1]


def test_a_wider_than_long_hull_is_refused_by_name():
    with pytest.raises(ValueError, match=r"D_hull = 0\.5 m exceeds its length L_hull = 0\.4 m"):
        Hull(L=0.4, D=0.5, rho=1000.0).lamb_coefficients()


@pytest.mark.parametrize("length, diameter", [(0.17, 0.17), (0.5, 0.17), (1.01, 0.17), (3.0, 0.17)])
def test_the_card_renders_for_any_hull(length, diameter):
    texts, numbers = render(vehicle_with_hull(length, diameter))
    assert all(text.strip() for text in texts)
    if length == diameter:
        assert numbers["munk_lamb"] == "0" and numbers["cancel_pct"] == NOT_DEFINED
    else:
        assert numbers["cancel_pct"] != NOT_DEFINED and float(numbers["munk_lamb"]) > 0   # Xudot - Zwdot
