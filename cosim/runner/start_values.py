"""The start values of a run, in three steps: :func:`gather` them (the parameter
set's .ssv files, then the overrides, each found by name on the system),
:func:`convert` them (a value with a unit to the variable's unit, whole numbers
for an Integer), :func:`check` them (type and declared range).

Every refusal names where the value came from (the .ssv inside its .ssp, the
scenario file, the --set flag or the API's overrides); :func:`start_values` runs
the three steps and refuses all the problems they found at once.
"""
import math
from dataclasses import dataclass

from .. import quantities
from ..catalog import PARAMETER_SETS, VARIANTS
from ..errors import ScenarioError, SystemDescriptionError, UnitError, did_you_mean
from ..system.ssd import describe_source
from ..system.ssv import bound_parameter_file, read_ssv
from .checks import driven_inputs

SETTABLE = ("parameter", "input")  # the causalities a start value may set


@dataclass
class StartValue:
    """One value to set before initialization, and where it came from."""
    component: str
    variable: str
    value: object
    where: str              # the .ssv inside its .ssp, the scenario file, the flag or "overrides"
    unit: str = ""          # the unit the .ssv wrote it in, if any
    override: bool = False  # given by the scenario, a flag or the API, not by the parameter set

    @property
    def key(self):
        return f"{self.component}.{self.variable}"


def check_parameter_set(parameter_set, where=""):
    """Refuse a parameter set we have no .ssv files for; ``where`` names who asked for it."""
    if parameter_set not in PARAMETER_SETS:
        raise ScenarioError(f"{where + ': ' if where else ''}parameter set {parameter_set!r} is not one of "
                            f"{', '.join(PARAMETER_SETS)}{did_you_mean(parameter_set, PARAMETER_SETS)}")


def start_values(system, parameter_set, overrides, sources=None):
    """({component: {variable: value}}, {key: {value, unit, source}} of the overrides):
    the set's .ssv files plus the overrides, checked by name, type and declared
    range, a value given with a unit ("3 deg/cm") converted to the variable's unit."""
    check_parameter_set(parameter_set)
    problems = []
    gathered = gather(system, parameter_set, overrides, sources or {}, problems)
    checked = check(system, convert(system, gathered, problems), problems)
    if problems:
        raise ScenarioError("; ".join(problems))
    values = {name: {} for name in system.components}
    for start in checked.values():
        values[start.component][start.variable] = start.value
    # with no problem, every override was gathered, converted and checked
    overrides_applied = [checked[tuple(key.split("."))] for key in overrides]
    return values, {start.key: {"value": start.value,
                                "unit": system.components[start.component].variables[start.variable].unit or "",
                                "source": start.where}
                    for start in overrides_applied}


# -- gather ----------------------------------------------------------------------------------------
def gather(system, parameter_set, overrides, sources, problems):
    """{(component, variable): StartValue}: the parameter set's, each override in its
    place; an override that names nothing settable is a problem, not a value."""
    gathered = _from_parameter_files(system, parameter_set)
    driven = driven_inputs(system)
    for key, value in overrides.items():
        where = sources.get(key, "overrides")
        problem = _not_settable(system, key, where, driven)
        if problem:
            problems.append(problem)
            continue
        component, variable = key.split(".")
        gathered[component, variable] = StartValue(component, variable, value, where, override=True)
    return gathered


def _from_parameter_files(system, parameter_set):
    gathered = {}
    for name in system.components:
        path = bound_parameter_file(system, name, parameter_set)
        if path is None:
            continue
        source, units = describe_source(system, path), {}
        try:
            values = read_ssv(path, units)
        except SystemDescriptionError as error:  # name the file inside its archive, not the temporary copy
            raise SystemDescriptionError([p.replace(str(path), source) for p in error.problems]) from None
        for variable, value in values.items():
            gathered[name, variable] = StartValue(name, variable, value, source, units.get(variable, ""))
    return gathered


def _not_settable(system, key, where, driven):
    """Why the override ``key`` cannot be set (no such component or parameter or input,
    or an input a connection drives), or None."""
    component, variable = key.split(".")
    if component not in system.components:
        return (f"{where}: no component {component!r}{did_you_mean(component, system.components)} "
                "(components: " + ", ".join(system.components) + ")")
    settable = _settable(system, component)
    if variable not in settable:
        return (f"{where}: component {component} has no parameter or input {variable!r}"
                f"{suggest_variable(variable, settable)} (`uuv-cosim show {component}` lists them)")
    if (component, variable) in driven:
        return (f"{where}: {key} is an input the connection from {driven[component, variable]} "
                f"drives, so a value set here is overwritten at once: set {driven[component, variable]} "
                "(or its parameters) instead")
    return None


def _settable(system, component):
    return {name: v for name, v in system.components[component].variables.items() if v.causality in SETTABLE}


def suggest_variable(name, variables):
    """A did-you-mean by spelling, else by the words of the variables' descriptions
    (``mass`` -> ``m``, "vehicle mass")."""
    hint = did_you_mean(name, variables)
    if hint:
        return hint
    word = name.lower()
    described = [v for v in variables.values() if v.description and word in v.description.lower().split()]
    if described:
        return " (did you mean " + ", ".join(f"{v.name!r}, {v.description}" for v in described[:3]) + "?)"
    return ""


# -- convert ---------------------------------------------------------------------------------------
def convert(system, gathered, problems):
    """The gathered values in their variables' units: an override written with a unit
    ("3 deg/cm"), a whole number for an Integer, an .ssv value in another unit; a
    value that cannot be converted is a problem and is dropped."""
    converted = {}
    for key, start in gathered.items():
        declared = system.components[start.component].variables.get(start.variable)
        numeric = declared is not None and declared.causality in SETTABLE and declared.type in ("Real", "Integer")
        try:
            if numeric and start.override and isinstance(start.value, str):
                start.value = _number_from_text(start, declared)
            elif numeric and start.unit and start.unit != (declared.unit or ""):
                written = f"{start.value!r} {quantities.pint_expression(start.unit)}"
                start.value = quantities.convert(written, declared.unit,
                                                 f"{start.where}: {start.variable} (unit {start.unit!r})")
        except (UnitError, ScenarioError) as error:
            problems.append(str(error))
            continue
        converted[key] = start
    return converted


def _number_from_text(start, declared):
    """An override written as text ("3 deg/cm", "2") in the variable's unit, whole for an Integer."""
    value = quantities.convert(start.value, declared.unit, f"{start.where}: {start.key}")
    if declared.type != "Integer":
        return value
    if value != round(value):
        raise ScenarioError(f"{start.where}: {start.key} = {value!r}: {start.key} is an Integer")
    return int(round(value))


# -- check -----------------------------------------------------------------------------------------
def check(system, converted, problems):
    """The converted values that their variables take: settable, of the variable's type
    (an override), within the declared range; each refusal is a problem."""
    specs = {name: block_specs(system, name) for name in system.components}
    checked = {}
    for key, start in converted.items():
        declared = system.components[start.component].variables.get(start.variable)
        problem = (_not_declared(system, start, declared) or _wrong_type(start, declared)
                   or _out_of_range(start, declared, specs[start.component].get(start.variable)))
        if problem:
            problems.append(problem)
            continue
        checked[key] = start
    return checked


def _not_declared(system, start, declared):
    if declared is None or declared.causality not in SETTABLE:
        return (f"{start.where}: component {start.component} has no parameter or input {start.variable!r}"
                f"{suggest_variable(start.variable, _settable(system, start.component))}")
    return None


def _wrong_type(start, declared):
    """An override's Python type against the variable's FMI type (the .ssv's are typed by the file)."""
    value = start.value
    if start.override and ((declared.type == "String") != isinstance(value, str)
                           or (declared.type == "Boolean") != isinstance(value, bool)):
        return f"{start.where}: {start.key} = {value!r}: {start.key} is a {declared.type}"
    return None


def _out_of_range(start, declared, spec):
    """Outside the range our block declares (``spec``), else the FMU's min and max."""
    if declared.type not in ("Real", "Integer"):
        return None
    value = start.value
    low = float(declared.min) if declared.min is not None else -math.inf
    high = float(declared.max) if declared.max is not None else math.inf
    # our block's own declaration knows exclusive bounds (m > 0), FMI's min and max do not
    if not (spec.problem(value) if spec is not None else not low <= value <= high):
        return None
    unit = f" {declared.unit}" if declared.unit else ""
    interval = format_interval(spec, declared)
    return f"{start.where}: {start.key} = {value!r}{unit} is outside its declared range {interval}"


def format_interval(spec, declared):
    """The declared range as our block declares it, else as the FMU's min and max do."""
    if spec is not None:
        return quantities.format_range(spec)
    return f"[{declared.min or '-inf'}, {declared.max or 'inf'}]"


def block_specs(system, component):
    """{parameter: ParameterSpec} of a component built from one of our blocks (found by
    its FMU's model identifier), {} for any other FMU."""
    identifier = system.components[component].model_description.coSimulation.modelIdentifier
    for recipe in VARIANTS.get(component, {}).values():
        if recipe.identifier == identifier:
            return recipe.slave_class().specs
    return {}
