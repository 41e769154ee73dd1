"""A constant current: the environment with a steady mean and no fluctuation.

The same model as ``model.py`` with the overlay ``parameters_constant.json`` as defaults:
a uniform current of 0.2 m/s towards north, constant in time and space. A
constant uniform current is an inertial frame moving with the water, so a
vehicle started with the water's velocity moves relative to the water exactly
as it would in still water (Galilean invariance, tests/test_environment.py);
set ``mean_N``, ``mean_E``, ``mean_D`` for another current.
"""
from pathlib import Path

from ..common.parameters import load_overlay
from .model import SPECS as STILL_SPECS
from .model import Current

OVERLAY_FILE = Path(__file__).with_name("parameters_constant.json")
SPECS = load_overlay(STILL_SPECS, OVERLAY_FILE)


class ConstantCurrent(Current):
    """The current of ``parameters_constant.json``: a steady mean, sigma = 0."""

    specs = SPECS
