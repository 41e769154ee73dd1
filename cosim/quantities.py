"""Values with units on the command line and in scenario and sweep files.

``--set "controller.K_z=3 deg/cm"`` (the paper's way of writing K_z) becomes
300.0 in the variable's declared unit (deg/m): the FMU's UnitDefinitions say
what the target is, pint parses and converts. A unit of another dimension is
refused. A bare number is taken in the declared unit.
"""
import functools
import math
import re

from .errors import UnitError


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
