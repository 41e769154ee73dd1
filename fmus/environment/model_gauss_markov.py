"""A Gauss-Markov current: the environment with a mean and a seeded first-order
Gauss-Markov fluctuation on every axis.

The same model as ``model.py`` with the overlay ``parameters_gauss_markov.json`` as
defaults: a mean of 0.1 m/s towards north with fluctuations of 0.05 m/s
standard deviation in the horizontal and 0.005 m/s in the vertical, correlated
over tau_c = 30 s, drawn afresh for every seed. The fluctuation's variance
and correlation time are the closed-form ones of the process at any sample
period (tests/test_environment.py checks them on a long seeded run).
"""
from pathlib import Path

from ..common.parameters import load_overlay
from .model import SPECS as STILL_SPECS
from .model import Current

OVERLAY_FILE = Path(__file__).with_name("parameters_gauss_markov.json")
SPECS = load_overlay(STILL_SPECS, OVERLAY_FILE)


class GaussMarkovCurrent(Current):
    """The current of ``parameters_gauss_markov.json``: mean plus a first-order Gauss-Markov fluctuation."""

    specs = SPECS
