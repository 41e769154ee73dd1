"""What each run of a sweep starts from: the scenario with the spec's fixed
parameters, one run's values and seed on top, and the value a relative draw
multiplies.

Shared by the workers (:mod:`cosim.study.workers`, setting up each run) and the
check before any run (:mod:`cosim.study.validation`), so that both see a run's
start values the same way; the values themselves are checked and converted by
the runner's start-value check (:func:`cosim.runner.start_values.start_values`).
"""
import copy

from ..errors import ScenarioError, SweepError, SystemDescriptionError
from ..runner.start_values import start_values
from ..system.ssv import bound_parameter_file, read_ssv


def base_scenario(scenario, spec):
    """A copy of the scenario with the spec's fixed parameters: what every run starts from."""
    scenario = copy.deepcopy(scenario)
    for variable, value in spec.parameters.items():
        scenario.parameters[variable] = value
        scenario.sources[variable] = f"{spec.where}: parameters"
    return scenario


def run_scenario(system, scenario, spec, run, row):
    """The scenario of one run (a :class:`cosim.study.expansion.RunSpec`); the values
    it sets (relative draws scaled), its variants and its seed go into ``row``."""
    scenario = base_scenario(scenario, spec)
    for variable, value, relative in run.values:
        row[variable] = value * nominal_value(system, scenario, variable) if relative else value
        scenario.parameters[variable] = row[variable]
        scenario.sources[variable] = f"sweep run {run.run_id}"
    row["use"] = run.use_label
    if run.seed is not None:
        row["seed"] = run.seed
        seeded = seeded_components(system)
        if not seeded:
            raise ScenarioError(f"seeds: no component of this system has a seed parameter "
                                f"(variants: {run.use_label})")
        for name in seeded:
            scenario.parameters[f"{name}.seed"] = run.seed
            scenario.sources[f"{name}.seed"] = f"sweep run {run.run_id} seed"
    return scenario


def nominal_value(system, scenario, variable):
    """The value a relative draw multiplies: the scenario's, else the parameter set's, else the start."""
    if variable in scenario.parameters:
        value = scenario.parameters[variable]
        if isinstance(value, str):  # with a unit
            value = checked_value(system, scenario, variable, value, scenario.sources.get(variable, variable))
        return float(value)
    component, name = variable.split(".")
    if component not in system.components:
        raise ScenarioError(f"[random] {variable}: no component {component!r}")
    ssv = bound_parameter_file(system, component, scenario.parameter_set)
    values = read_ssv(ssv) if ssv else {}
    if name in values:
        return float(values[name])
    for v in system.components[component].model_description.modelVariables:
        if v.name == name and v.start is not None:
            return float(v.start)
    raise ScenarioError(f"[random] {variable}: no value to scale (relative = true)")


def seeded_components(system):
    """The components with a ``seed`` parameter."""
    return [name for name, c in system.components.items()
            if any(v.name == "seed" and v.causality == "parameter" for v in c.model_description.modelVariables)]


def checked_values(system, scenario, values, sources):
    """{variable: value in its declared unit} of checked start values (SweepError)."""
    try:
        _, applied = start_values(system, scenario.parameter_set, values, sources)
    except (ScenarioError, SystemDescriptionError) as error:
        raise SweepError(str(error)) from None
    return {variable: applied[variable]["value"] for variable in values}


def checked_value(system, scenario, variable, value, where):
    """One start value checked and in its declared unit (SweepError naming ``where``)."""
    return checked_values(system, scenario, {variable: value}, {variable: where})[variable]
