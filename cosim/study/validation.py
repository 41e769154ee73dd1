"""A sweep spec against the systems it runs: every name and value checked, and
converted to the variable's declared unit, before any run and any file.

Names come with a "did you mean"; grid, choice, uniform and integers values
must lie in the variable's declared range (a normal's mean too: a draw beyond
the range is a failed row). With several variants (``use``), a value must mean
the same in each of them.
"""
import copy

from ..errors import ScenarioError, SweepError, did_you_mean
from ..runner.checks import record_list
from ..runner.results import variants_of
from .run_setup import base_scenario, checked_value, checked_values, nominal_value, seeded_components


def check_values(spec, scenario, systems):
    """The spec with every value checked against each of the sweep's loaded
    systems (:func:`cosim.runner.start_values.start_values`: names with a did-you-mean, types, declared
    ranges) and every value with a unit converted to the variable's declared unit;
    ``units`` {variable: declared unit} filled in. Checked: ``parameters`` (with the
    scenario's), each grid value, each choice, the bounds of uniform and integers,
    a normal's mean (relative draws as factors on the run's value), ``traces``
    against what the runs record, ``seeds`` against the components' seed
    parameters. SweepError naming the spec file, the key and the value."""
    checked = copy.deepcopy(spec)
    converted = {}   # (kind, key, index) -> value in the declared unit, the same in every system
    base = base_scenario(scenario, spec)
    for system in systems:
        _check_parameters(spec, system, base, converted)
        _check_grid(spec, system, base, converted)
        _check_random(spec, system, base, converted)
        for variable in spec.variables:
            _agree(checked.units, variable, _declared_unit(system, variable), f"{spec.where}: {variable}'s unit")
        _check_traces(spec, system, base)
        _check_seeds(spec, system)
    for (kind, key, i), value in converted.items():
        if kind == "parameters":
            checked.parameters[key] = value
        else:
            (checked.grid[key] if kind == "grid" else checked.random[key].arguments)[i] = value
    return checked


def _check_parameters(spec, system, base, converted):
    fixed = checked_values(system, base, base.parameters, base.sources)
    for variable in spec.parameters:
        _agree(converted, ("parameters", variable, None), fixed[variable], f"{spec.where}: parameters {variable}")


def _check_grid(spec, system, base, converted):
    for variable, values in spec.grid.items():
        for i, value in enumerate(values):
            _agree(converted, ("grid", variable, i),
                   checked_value(system, base, variable, value, f"{spec.where}: [grid]"),
                   f"{spec.where}: [grid] {variable}")


def _check_random(spec, system, base, converted):
    """Each draw's choices or bounds (a normal: its mean), as factors on the run's value when relative."""
    for key, draw in spec.random.items():
        arguments = [draw.arguments[0]] if draw.kind == "normal" else draw.arguments
        label = (f"{spec.where}: [random] {key} {draw.kind} = {draw.arguments!r}"
                 f"{' (relative)' if draw.relative else ''}")
        for target in draw.targets:
            for i, value in enumerate(arguments):
                if draw.relative:
                    value *= _nominal_named(system, base, target, label)
                value = checked_value(system, base, target, value, label)
                if draw.kind == "choice" and not draw.relative:
                    _agree(converted, ("random", key, i), value, f"{label}: {target}")


def _check_traces(spec, system, base):
    try:
        recorded = [f"{c}.{v}" for c, v in record_list(system, base)]
    except ScenarioError as error:
        raise SweepError(str(error)) from None
    for name in spec.traces:
        if name not in recorded:
            raise SweepError(f"{spec.where}: traces: {name!r} is not recorded in these runs"
                             f"{did_you_mean(name, recorded)} (`uuv-cosim show` lists the outputs)")


def _check_seeds(spec, system):
    if spec.seeds and not seeded_components(system):
        raise SweepError(f"{spec.where}: seeds = {spec.seeds!r}: no component of this system has a seed parameter "
                         f"(variants: {' '.join(f'{b}={v}' for b, v in variants_of(system).items())})")


def _nominal_named(system, scenario, variable, where):
    """The value a relative draw multiplies; an unknown variable named with a did-you-mean."""
    try:
        return nominal_value(system, scenario, variable)
    except ScenarioError as error:
        checked_value(system, scenario, variable, 1.0, where)  # refuses an unknown name, with a did-you-mean
        raise SweepError(f"{where}: {error}") from None


def _declared_unit(system, variable):
    component, name = variable.split(".")
    return system.components[component].variables[name].unit or ""


def _agree(table, key, value, where):
    """table[key] = value, refused when another system (a variant) gave another value."""
    if table.setdefault(key, value) != value:
        raise SweepError(f"{where}: {table[key]!r} in one variant of the system, {value!r} in another "
                         "(declared in different units): sweep the variants apart")
