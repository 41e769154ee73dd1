"""The model card ``docs/model.md``, rendered (``uuv-cosim modelcard`` writes or checks it).

The card is rendered from three sources so that it cannot drift from the code:

* the parameter files ``fmus/<block>/parameters.json`` (every parameter with
  unit, value in each parameter set, description and source);
* the slave classes' ports (``VehicleSlave.inputs`` / ``.outputs`` etc.);
* the numbers the prose quotes, computed in :mod:`cosim.reports.card_numbers`.

All prose is in ``modelcard_text/*.md``: templates whose ``{names}`` are filled
from those numbers and tables (a literal brace is written twice). This module
only turns parameters and ports into Markdown tables and puts the parts in order.
"""
import importlib
import math
from dataclasses import dataclass
from pathlib import Path

from ..catalog import DEFAULT_VARIANTS, PARAMETER_SETS, VARIANTS
from ..quantities import format_range
from . import derivation
from .card_numbers import CALIBRATIONS, full_vehicle_numbers, open_loop_steady_states, prose_numbers, quoted

SOURCE_KINDS = ("paper", "derived", "calibrated", "assumed", "chosen", "interface", "ideal")
PROSE_DIR = Path(__file__).resolve().parent / "modelcard_text"


def _text(name):
    """The template ``modelcard_text/<name>.md``."""
    return (PROSE_DIR / f"{name}.md").read_text(encoding="utf-8")


# --------------------------------------------------------------------------
# the blocks, from the build recipes (one FMU per block)
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Block:
    """One FMU of the card: folder name, FMI model identifier, slave class, model module."""
    name: str
    identifier: str
    slave: type
    model: object

    @property
    def specs(self):
        return self.slave.specs


def blocks():
    """The blocks (the four of Fig. 7 and the environment) in the order of the build recipes."""
    found = []
    for block, variant in DEFAULT_VARIANTS.items():
        recipe = VARIANTS[block][variant]
        model_module = importlib.import_module(f"fmus.{recipe.block}.{recipe.model_module}")
        found.append(Block(recipe.block, recipe.identifier, recipe.slave_class(), model_module))
    return tuple(found)


def variant_blocks():
    """Every non-default variant as a Block (model: its own module fmus/<block>/<variant>.py)."""
    found = []
    for block, variants in VARIANTS.items():
        for name, recipe in variants.items():
            if name == DEFAULT_VARIANTS[block]:
                continue
            model_module = importlib.import_module(f"fmus.{block}.{recipe.model_module}")
            found.append((name, Block(block, recipe.identifier, recipe.slave_class(), model_module)))
    return found


# --------------------------------------------------------------------------
# tables
# --------------------------------------------------------------------------
def format_value(value, kind="Real", digits=5):
    """A parameter value for a table: booleans as true/false, strings as code, integers exact,
    reals with ``digits`` significant digits (no negative zero)."""
    if kind == "Boolean" or isinstance(value, bool):
        return "true" if value else "false"
    if kind == "String" or isinstance(value, str):
        return f"`{value}`"
    if kind == "Integer":
        return str(int(value))
    return quoted(value, digits)


def _cell(text):
    """Text safe inside a Markdown table cell."""
    return str(text).replace("\\", "\\\\").replace("|", "\\|").replace("*", "\\*").replace("\n", " ")


def _unit(unit):
    return f"`{unit}`" if unit else "-"


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _set_label(set_name):
    return set_name.capitalize()     # gen2 -> Gen2, as the paper names its vehicles


def _source(spec):
    sources = [spec.sources.get(s, "") for s in PARAMETER_SETS]
    if len(set(sources)) == 1:
        return _cell(sources[0])
    return "; ".join(f"{_set_label(s)}: {_cell(source)}" for s, source in zip(PARAMETER_SETS, sources))


def parameter_table(specs):
    """Every parameter of ``specs``: name, unit, value per set, range, description, source."""
    rows = []
    for name, spec in specs.items():
        label = f"`{name}`" + (" (tunable)" if spec.variability == "tunable" else "")
        rows.append([label, _unit(spec.unit)] + [format_value(spec.values[s], spec.type) for s in PARAMETER_SETS]
                    + [format_range(spec, "bounds"), _cell(spec.description), _source(spec)])
    header = ["parameter", "unit"] + [_set_label(s) for s in PARAMETER_SETS] + ["range", "description", "source"]
    return _table(header, rows)


def input_table(block):
    if not block.slave.inputs:
        return "None: the block's outputs depend on its parameters and on time only."
    rows = [[f"`{p.name}`", _unit(p.unit), format_value(p.start), _cell(p.description)]
            for p in block.slave.inputs]
    return _table(["input", "unit", "start", "description"], rows)


def output_table(block):
    all_inputs = {p.name for p in block.slave.inputs}
    rows = []
    for port in block.slave.outputs:
        if not port.depends_on:
            direct = "-"
        elif set(port.depends_on) == all_inputs:
            direct = "all inputs"
        else:
            direct = ", ".join(f"`{n}`" for n in port.depends_on)
        rows.append([f"`{port.name}`", _unit(port.unit), _cell(port.description), direct])
    return _table(["output", "unit", "description", "direct feed-through from"], rows)


def block_table(all_blocks):
    """One row per FMU: identifier, folder, what it is, how many parameters, inputs, outputs."""
    return _table(["FMU", "block", "what it is", "parameters", "inputs", "outputs"],
                  [[f"`{b.identifier}`", f"`fmus/{b.name}`", _cell(b.slave.description), str(len(b.specs)),
                    str(len(b.slave.inputs)), str(len(b.slave.outputs))] for b in all_blocks])


# the steady states in the units the paper quotes them
_TARGET_FORMAT = {"yaw": (math.degrees, "deg/s"), "heave": (lambda v: 100 * v, "cm/s"),
                  "surge": (lambda v: v, "m/s")}


def calibration_table(all_blocks):
    """One row per calibration: parameters, set, open-loop run, target, value, recomputed steady state."""
    specs = {block.name: block.specs for block in all_blocks}
    steady = {s: open_loop_steady_states(s) for s in PARAMETER_SETS}
    rows = []
    for cal in CALIBRATIONS:
        convert, unit = _TARGET_FORMAT[cal.steady]
        values = ", ".join(f"{n} = {format_value(specs[cal.block][n].values[cal.set_name])} "
                           f"{specs[cal.block][n].unit}" for n in cal.names)
        rows.append([", ".join(f"`{n}`" for n in cal.names) + f" ({cal.block})", cal.set_name, _cell(cal.run),
                     f"{format_value(convert(derivation.PAPER[cal.target]), digits=3)} {unit}",
                     _cell(values), f"{format_value(convert(steady[cal.set_name][cal.steady]), digits=5)} {unit}",
                     _cell(cal.how)])
    return _table(["parameter", "set", "calibrated to (open-loop run)", "target", "value",
                   "steady state of the parameter files", "how"], rows)


# --------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------
def _equations(block):
    return (block.model.__doc__ or "").strip("\n")


def _block_section(block):
    return _text("block_section").format(
        name=block.name, identifier=block.identifier, intro=_text(f"block_intro_{block.name}").rstrip("\n"),
        equations=_equations(block), parameter_count=len(block.specs), parameter_table=parameter_table(block.specs),
        input_count=len(block.slave.inputs), input_table=input_table(block),
        output_count=len(block.slave.outputs), output_table=output_table(block))


def _variant_section(name, block, default):
    differing = {parameter: spec for parameter, spec in block.specs.items()
                 if parameter not in default.specs or spec != default.specs[parameter]}
    same_ports = (tuple(block.slave.inputs) == tuple(default.slave.inputs)
                  and [p.name for p in block.slave.outputs] == [p.name for p in default.slave.outputs])
    return _text("variant_section").format(
        name=block.name, variant=name, identifier=block.identifier, model_file=Path(block.model.__file__).name,
        same_ports="Same inputs and outputs as the default block. " if same_ports else "",
        equations=_equations(block), parameter_count=len(differing), parameter_table=parameter_table(differing))


def render():
    """The model card as Markdown."""
    all_blocks = blocks()
    values = dict(prose_numbers(), block_table=block_table(all_blocks),
                  calibration_table=calibration_table(all_blocks))
    full = full_vehicle_numbers()
    parts = [_text("header")]
    parts += [_text(name).format(**values) for name in ("intro", "choices", "calibration")]
    parts += [_text(name).format(**full) for name in ("full_vehicle", "stability")]
    parts += [_text("gaps"), _text("blocks")]
    parts += [_block_section(b) for b in all_blocks]
    by_name = {b.name: b for b in all_blocks}
    variants = variant_blocks()
    if variants:
        parts.append(_text("variants"))
        parts += [_variant_section(name, b, by_name[b.name]) for name, b in variants]
    return "\n".join(part.rstrip("\n") + "\n" for part in parts)
