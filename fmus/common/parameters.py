"""Block parameter files: one ``parameters.json`` per block is the single
source of every parameter's unit, description, valid range, value per
parameter set (``gen2``, ``gen1``, ...) and the source of that value.

File layout::

    {"parameters": {
        "m": {"unit": "kg", "description": "...",
              "min": 0, "min_exclusive": true,          # optional range
              "type": "Real" | "Integer" | "Boolean" | "String",  # default Real
              "variability": "fixed" | "tunable",       # default fixed
              "values": {"gen2": 15.7, "gen1": 1.0},
              "sources": {"gen2": "derived: ...", "gen1": "..."}}}}

Values of derived parameters are written by ``uuv-cosim derive``, never
edited by hand.
"""
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Dict, Optional

DEFAULT_SET = "gen2"
@dataclass(frozen=True)
class ParameterSpec:
    """One model parameter as the parameter file declares it."""
    name: str
    unit: str
    description: str
    values: Dict[str, float]
    sources: Dict[str, str]
    type: str = "Real"
    variability: str = "fixed"
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    min_exclusive: bool = False
    max_exclusive: bool = False

    @property
    def default(self):
        """The value in the default (Gen2) set."""
        return self.values[DEFAULT_SET]

    def problem(self, value):
        """Why ``value`` is not acceptable for this parameter, or None."""
        if self.type == "Boolean":
            return None
        if self.type == "String":  # any text; the model checks what it means
            return None if isinstance(value, str) else f"parameter {self.name} = {value!r} is not a string"
        try:
            number = float(value)
        except (TypeError, ValueError):
            return f"parameter {self.name} = {value!r} is not a number"
        if not math.isfinite(number):
            return f"parameter {self.name} = {value!r} is not finite"
        if self.type == "Integer" and number != int(number):
            return f"parameter {self.name} = {value!r} is not an integer"
        unit = f" {self.unit}" if self.unit not in ("", "1") else ""
        if self.minimum is not None:
            low = self.minimum
            if number < low or (self.min_exclusive and number == low):
                sign = ">" if self.min_exclusive else ">="
                return (f"parameter {self.name} = {value!r}{unit} is out of range: "
                        f"it must be {sign} {low:g}{unit}")
        if self.maximum is not None:
            high = self.maximum
            if number > high or (self.max_exclusive and number == high):
                sign = "<" if self.max_exclusive else "<="
                return (f"parameter {self.name} = {value!r}{unit} is out of range: "
                        f"it must be {sign} {high:g}{unit}")
        return None


def load_specs(path):
    """Read a block's parameter file into ``{name: ParameterSpec}`` (file order)."""
    path = Path(path)
    with open(path, encoding="utf-8") as file:
        document = json.load(file)
    return _specs_from_entries(document["parameters"])


def _specs_from_entries(entries):
    specs = {}
    for name, entry in entries.items():
        specs[name] = ParameterSpec(
            name=name, unit=entry["unit"], description=entry["description"],
            values=dict(entry["values"]), sources=dict(entry["sources"]),
            type=entry.get("type", "Real"), variability=entry.get("variability", "fixed"),
            minimum=entry.get("min"), maximum=entry.get("max"),
            min_exclusive=entry.get("min_exclusive", False),
            max_exclusive=entry.get("max_exclusive", False))
    return specs


def load_overlay(specs, path, entries=None):
    """``specs`` with the values and sources of the overlay file at ``path`` replacing theirs.

    A variant's overlay names only the parameters whose values differ from the
    block's; unit, description, type and range stay the block's (a unit given
    in the overlay must equal the block's, a check of the conversion to SI).
    """
    if entries is None:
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


def load_extension(specs, path):
    """``specs`` overlaid and extended by the file at ``path``: an entry that names one of
    ``specs`` is an overlay (values and sources, as :func:`load_overlay`), any other entry
    is a new parameter with its full declaration (unit, description, range, ...), as in a
    block's parameter file. For a variant that adds physics, and parameters, to its block."""
    with open(path, encoding="utf-8") as file:
        entries = json.load(file)["parameters"]
    overlay = {name: entry for name, entry in entries.items() if name in specs}
    extended = dict(specs)
    if overlay:
        extended = load_overlay(specs, path, entries=overlay)
    added = {name: entry for name, entry in entries.items() if name not in specs}
    missing = [name for name, entry in added.items() if "unit" not in entry or "description" not in entry]
    if missing:
        raise KeyError(f"{Path(path).name}: new parameter(s) {', '.join(missing)} need a unit and a description "
                       "(or the name is misspelt; the block's: " + ", ".join(specs) + ")")
    extended.update(_specs_from_entries(added))
    return extended


def parameter_set(specs, set_name=DEFAULT_SET):
    """The values of one named set, ``{name: value}``."""
    missing = [name for name, spec in specs.items() if set_name not in spec.values]
    if missing:
        raise KeyError(f"parameter set {set_name!r} has no value for {', '.join(missing)}")
    return {name: spec.values[set_name] for name, spec in specs.items()}


def resolve(specs, overrides=None, set_name=DEFAULT_SET):
    """Values of ``set_name`` with ``overrides`` applied, checked against the specs.

    Raises ValueError that names every parameter at fault and its value.
    """
    values = parameter_set(specs, set_name)
    for name, value in (overrides or {}).items():
        if name not in specs:
            raise ValueError(f"unknown parameter {name!r}; known: {', '.join(specs)}")
        values[name] = value
    problems = [p for p in (specs[n].problem(v) for n, v in values.items()) if p]
    if problems:
        raise ValueError("; ".join(problems))
    return values
