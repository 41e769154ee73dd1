"""Values with units on the command line and in scenario and sweep files.

``--set "controller.K_z=3 deg/cm"`` (the paper's way of writing K_z) becomes
300.0 in the variable's declared unit (deg/m): the FMU's UnitDefinitions say
what the target is, pint parses and converts. A unit of another dimension is
refused. A bare number is taken in the declared unit.

A value shown in a unit (a scenario's description, ``{controller.z_com:cm}``) is
scaled by :func:`display_factor` when both units are products of the units the
blocks declare (fmus/common/units.py) with SI prefixes: that needs no pint, whose
import and registry cost a run most of a second; any other unit goes to pint.
"""
import functools
import math
import re

from fmus.common.units import UNITS

from .errors import UnitError

# the blocks' one-word units (m, s, kg, rad, deg, N, Hz): SI base exponents and factor to SI
_WORDS = {name: definition for name, definition in UNITS.items() if name.isalpha()}
_PREFIXES = {"k": 1e3, "h": 1e2, "d": 1e-1, "c": 1e-2, "m": 1e-3, "u": 1e-6, "n": 1e-9}
_FACTOR = re.compile(r"([A-Za-z]+)(\d+)?")


@functools.lru_cache(maxsize=1)
def _registry():
    import pint
    return pint.UnitRegistry()


def pint_expression(fmi_unit):
    """An FMI unit name (``kg.m2/s``, ``m/s2``, ``rad/s/sqrt(Hz)``) as a pint expression."""
    if fmi_unit in (None, "", "1"):
        return "dimensionless"
    text = fmi_unit.replace("sqrt(Hz)", "Hz**0.5")
    text = re.sub(r"(?<=[A-Za-z])(\d+)", r"**\1", text)  # m2 -> m**2
    return text.replace(".", "*")


def _in_si(unit):
    """(SI base exponents, factor to SI) of a unit written as FMI writes them (``deg/cm``,
    ``kg.m2/s``, ``1/rad``), from :data:`_WORDS` and SI prefixes; None for anything else."""
    exponents, factor = {}, 1.0
    for position, part in enumerate(unit.strip().split("/")):
        sign = 1 if position == 0 else -1
        for word in part.split("."):
            if word == "1" and position == 0:
                continue
            match = _FACTOR.fullmatch(word)
            if match is None:
                return None
            name, power = match.group(1), sign * int(match.group(2) or 1)
            if name in _WORDS:
                scale = 1.0
            elif name[0] in _PREFIXES and name[1:] in _WORDS and name[1:] != "kg":
                scale, name = _PREFIXES[name[0]], name[1:]
            else:
                return None
            base, to_si = _WORDS[name]
            for base_unit, exponent in base.items():
                exponents[base_unit] = exponents.get(base_unit, 0) + power * exponent
            factor *= (scale * to_si) ** power
    return {k: v for k, v in exponents.items() if v}, factor


def display_factor(fmi_unit, unit):
    """What a value in ``fmi_unit`` is multiplied by to show it in ``unit``; None when
    :func:`_in_si` reads either not, or they differ in dimension (pint decides then)."""
    source, target = _in_si(fmi_unit or "1"), _in_si(unit)
    if source is None or target is None or source[0] != target[0]:
        return None
    return source[1] / target[1]


def convert(text, fmi_unit, where):
    """``text`` ("3 deg/cm") as a float in ``fmi_unit``; UnitError naming ``where``."""
    registry = _registry()
    import pint
    try:
        quantity = registry.Quantity(text.strip())
    except (pint.errors.PintError, ValueError, TypeError, AttributeError) as error:
        raise UnitError(f"{where}: cannot read {text.strip()!r} as a number with a unit ({error})") from None
    if not isinstance(quantity, registry.Quantity) or quantity.unitless:  # a bare number written as text
        value = float(getattr(quantity, "magnitude", quantity))
    else:
        try:
            value = float(quantity.to(pint_expression(fmi_unit)).magnitude)
        except pint.errors.DimensionalityError:
            raise UnitError(f"{where}: {text.strip()!r} is not in a unit of the variable's dimension "
                            f"(it is in {fmi_unit or '1'})") from None
        except (pint.errors.PintError, ValueError) as error:
            raise UnitError(f"{where}: cannot convert {text.strip()!r} to {fmi_unit}: {error}") from None
    if not math.isfinite(value):
        raise UnitError(f"{where}: {text.strip()!r} is not finite")
    return value


def format_range(spec, notation="interval"):
    """A parameter's declared range: ``"interval"`` as "(0, inf]" ("-" for a Boolean or
    String), ``"bounds"`` as ">= 0, < 1" ("" when unbounded, a Boolean or a String)."""
    if spec.type in ("Boolean", "String"):
        return "-" if notation == "interval" else ""
    if notation == "interval":
        low = "-inf" if spec.minimum is None else f"{spec.minimum:g}"
        high = "inf" if spec.maximum is None else f"{spec.maximum:g}"
        return f"{'(' if spec.min_exclusive else '['}{low}, {high}{')' if spec.max_exclusive else ']'}"
    low = "" if spec.minimum is None else f"{'>' if spec.min_exclusive else '>='} {spec.minimum:g}"
    high = "" if spec.maximum is None else f"{'<' if spec.max_exclusive else '<='} {spec.maximum:g}"
    return ", ".join(part for part in (low, high) if part)
