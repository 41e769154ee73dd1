"""The flapping fins' physics, from its definition rather than from its output: a step's output is
the time mean of the instantaneous forces over that step, and each fin strokes at its own phase."""
import math

import pytest
from scipy.integrate import quad

from fmus.fins.model import FIN_NAMES
from fmus.fins.model_flapping import FlappingFins

FINS = FlappingFins()
PERIOD = 1.0 / FINS.params["f_gait"]
COMMANDS = ((20.0, -35.0, 10.0, 45.0), (0.9, 0.3, 0.6, 0.1), 0.4)   # stroke bias (deg), curvature, U
SIGNALS = [f"{kind}_{fin}" for kind in ("thrust", "lift") for fin in FIN_NAMES] + ["X", "Z", "K", "M", "N"]


def instantaneous(t, commands=COMMANDS):
    return FINS.outputs_over(*commands, t, 0.0)


@pytest.mark.parametrize("start_in_stroke", [0.0, 0.13, 0.5, 0.77])
@pytest.mark.parametrize("step", [1e-6, 1e-3, 0.01, 0.2, 0.37 * PERIOD, PERIOD, 1.6 * PERIOD])
def test_a_steps_output_is_the_mean_of_the_instantaneous_forces(start_in_stroke, step):
    """Against a numerical integral of the instantaneous forces; steps that start anywhere in the
    stroke and are shorter and longer than a period (a whole period alone cancels the ripple)."""
    t0 = 12.0 + start_in_stroke * PERIOD
    mean = FINS.outputs_over(*COMMANDS, t0, step)
    for name in SIGNALS:
        integral, _ = quad(lambda t, name=name: instantaneous(t)[name], t0, t0 + step, epsabs=1e-13,
                           epsrel=1e-12, limit=200)
        assert mean[name] == pytest.approx(integral / step, rel=1e-7, abs=1e-7), name


@pytest.mark.parametrize("start_in_stroke", [0.0, 0.31, 0.9])
def test_the_short_step_limit_is_the_instantaneous_force(start_in_stroke):
    t0 = 3.0 + start_in_stroke * PERIOD
    now, short = instantaneous(t0), FINS.outputs_over(*COMMANDS, t0, 1e-9)
    for name in SIGNALS:
        assert short[name] == pytest.approx(now[name], rel=1e-6, abs=1e-6), name
    # and the ripple is really there: the force changes over the stroke
    assert abs(instantaneous(t0 + PERIOD / 4)["thrust_LF"] - now["thrust_LF"]) > 0.1


def test_mirror_symmetric_commands_give_no_yaw_and_no_roll_at_any_instant():
    left_right = ((15.0, -30.0, 15.0, -30.0), (0.8, 0.4, 0.8, 0.4), 0.5)   # LF LB RF RB
    for i in range(97):
        out = instantaneous(i * PERIOD / 37.0, left_right)
        assert out["thrust_LF"] == pytest.approx(out["thrust_RF"], abs=1e-12)
        assert out["thrust_LB"] == pytest.approx(out["thrust_RB"], abs=1e-12)
        assert out["N"] == pytest.approx(0.0, abs=1e-12) and out["K"] == pytest.approx(0.0, abs=1e-12)


def test_each_fin_strokes_at_its_own_phase_and_the_back_fins_lag_a_quarter_cycle():
    """With equal commands a fin's force at t is another's at t shifted by their phase
    difference; the back fins reach each stroke angle a quarter cycle after the front ones."""
    equal = ((10.0,) * 4, (0.7,) * 4, 0.3)
    omega = 2 * math.pi / PERIOD
    phases = dict(zip(FIN_NAMES, FINS.phases))
    for i in range(41):
        t = 5.0 + i * PERIOD / 41.0
        front_now = instantaneous(t, equal)
        for fin in FIN_NAMES:
            shifted = instantaneous(t - (phases[fin] - phases["LF"]) / omega, equal)
            for kind in ("thrust", "lift"):
                assert shifted[f"{kind}_{fin}"] == pytest.approx(front_now[f"{kind}_LF"], abs=1e-9)
        later = instantaneous(t + PERIOD / 4, equal)
        assert later["thrust_LB"] == pytest.approx(front_now["thrust_LF"], abs=1e-9)
        assert later["lift_RB"] == pytest.approx(front_now["lift_RF"], abs=1e-9)
