"""Realistic sensors: the Gen2 suite with the data-sheet characteristics of its parts.

The same measurement models as ``model.py`` (bias, white noise from a seeded
Mersenne Twister stream per channel, quantization, range, hard iron, sample and hold);
only the parameter values differ. ``parameters_realistic.json`` is an overlay of the
block's ``parameters.json``: for each parameter it names, its values and
sources replace the ideal ones, while unit, description, type and valid range
stay the block's (a unit in the overlay must equal the block's, as a check
that the data-sheet value was converted to the block's SI unit). Data-sheet
values: ITG-3200 gyro, ADXL345 accelerometer, HMC6343 compass (the paper's
"HMC5343"), SSI P51 pressure sensor read by the ATmega2560's 10-bit ADC;
each sensor sampled at its own period.
"""
from pathlib import Path

from ..common.parameters import load_overlay
from .model import SPECS as IDEAL_SPECS
from .model import Sensors

OVERLAY_FILE = Path(__file__).with_name("parameters_realistic.json")


SPECS = load_overlay(IDEAL_SPECS, OVERLAY_FILE)


class RealisticSensors(Sensors):
    """Sensors with the data-sheet parameters of ``parameters_realistic.json`` as defaults."""

    specs = SPECS
