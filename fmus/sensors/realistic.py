"""Realistic sensors: the Gen2 suite with the data-sheet characteristics of its parts.

The same measurement models as ``model.py`` (bias, white noise from a seeded
PCG64 stream per channel, quantization, range, hard iron, sample and hold);
only the parameter values differ. ``realistic.json`` is an overlay of the
block's ``parameters.json``: for each parameter it names, its values and
sources replace the ideal ones, while unit, description, type and valid range
stay the block's (a unit in the overlay must equal the block's, as a check
that the data-sheet value was converted to the block's SI unit). Data-sheet
values: ITG-3200 gyro, ADXL345 accelerometer, HMC6343 compass (the paper's
"HMC5343"), SSI P51 pressure sensor read by the ATmega2560's 10-bit ADC;
each sensor sampled at its own period.
"""
import json
from dataclasses import replace
from pathlib import Path

from .model import SPECS as IDEAL_SPECS, Sensors

OVERLAY_FILE = Path(__file__).with_name("realistic.json")


def load_overlay(specs, path):
    """``specs`` with the values and sources of the overlay file at ``path`` replacing theirs."""
    with open(path, encoding="utf-8") as file:
        entries = json.load(file)["parameters"]
    unknown = [name for name in entries if name not in specs]
    if unknown:
        raise KeyError(f"{Path(path).name}: unknown parameter(s) {', '.join(unknown)}; known: {', '.join(specs)}")
    overlaid = dict(specs)
    for name, entry in entries.items():
        spec = specs[name]
        if "unit" in entry and entry["unit"] != spec.unit:
            raise ValueError(f"{Path(path).name}: {name} in {entry['unit']!r}, the block's unit is {spec.unit!r}")
        if set(entry["values"]) != set(spec.values) or set(entry["sources"]) != set(spec.values):
            raise ValueError(f"{Path(path).name}: {name} must give a value and a source for each of "
                             + ", ".join(spec.values))
        overlaid[name] = replace(spec, values=dict(entry["values"]), sources=dict(entry["sources"]))
    return overlaid


SPECS = load_overlay(IDEAL_SPECS, OVERLAY_FILE)


class RealisticSensors(Sensors):
    """Sensors with the data-sheet parameters of ``realistic.json`` as defaults."""

    specs = SPECS
