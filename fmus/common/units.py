"""FMI 2.0 unit definitions for every unit the blocks use.

Each unit maps to its SI base-unit exponents and the factor to SI
(value_SI = factor * value). Noise densities per sqrt(Hz) have half-integer
exponents, which FMI 2.0 cannot state: they are declared without a BaseUnit.
"""
import math

DEG = math.pi / 180.0

UNITS = {
    "1": ({}, 1.0),
    "m": ({"m": 1}, 1.0),
    "s": ({"s": 1}, 1.0),
    "Hz": ({"s": -1}, 1.0),
    "kg": ({"kg": 1}, 1.0),
    "rad": ({"rad": 1}, 1.0),
    "deg": ({"rad": 1}, DEG),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "m/s": ({"m": 1, "s": -1}, 1.0),
    "m/s2": ({"m": 1, "s": -2}, 1.0),
    "rad/s": ({"rad": 1, "s": -1}, 1.0),
    "rad/s2": ({"rad": 1, "s": -2}, 1.0),
    "m3": ({"m": 3}, 1.0),
    "kg/m3": ({"kg": 1, "m": -3}, 1.0),
    "kg.m2": ({"kg": 1, "m": 2}, 1.0),
    "kg/m": ({"kg": 1, "m": -1}, 1.0),
    "kg/s": ({"kg": 1, "s": -1}, 1.0),
    "kg.m2/s": ({"kg": 1, "m": 2, "s": -1}, 1.0),
    "N/deg": ({"kg": 1, "m": 1, "s": -2, "rad": -1}, 1.0 / DEG),
    "N.s/m": ({"kg": 1, "s": -1}, 1.0),
    "deg/m": ({"rad": 1, "m": -1}, DEG),
    "deg/rad": ({}, DEG),
    "deg.s/rad": ({"s": 1}, DEG),
    "1/rad": ({"rad": -1}, 1.0),
    "s/rad": ({"s": 1, "rad": -1}, 1.0),
    "rad/s/sqrt(Hz)": (None, 1.0),
    "m/s2/sqrt(Hz)": (None, 1.0),
    "rad/sqrt(Hz)": (None, 1.0),
    "m/sqrt(Hz)": (None, 1.0),
}


def unit_element_attributes(name):
    """(BaseUnit attributes or None, factor) of a unit; KeyError for an unknown unit."""
    exponents, factor = UNITS[name]
    if exponents is None:
        return None
    attributes = {k: str(v) for k, v in exponents.items()}
    if factor != 1.0:
        attributes["factor"] = repr(factor)
    return attributes
