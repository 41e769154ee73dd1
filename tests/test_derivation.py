"""The parameter files hold exactly what cosim/derivation.py derives and calibrates."""
from cosim.derivation import derive_all, differences


def test_parameter_files_match_the_derivation():
    assert differences() == []


def test_gen2_cross_flow_coefficient_is_physical():
    # the yaw-test calibration lands where a ~1 m spheroid's cross-flow drag should (modelling notes: ~0.7)
    assert 0.5 < derive_all()["gen2"]["calibration"]["Cd_cross"] < 1.2
