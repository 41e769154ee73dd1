"""What a scenario asks of the system it runs on, checked before the run: that its
schedule sets inputs or tunable parameters no connection drives, that what it
records and plots exists, and which of its changes come too late to apply.
(Start values are checked in :mod:`cosim.runner.start_values`.)"""
from ..errors import ScenarioError, UnitError, did_you_mean
from ..quantities import convert


def driven_inputs(system):
    """{(component, input): "source.output"} of every input a connection drives."""
    return {(c.end_element, c.end_connector): f"{c.start_element}.{c.start_connector}" for c in system.connections}


def check_targets(system, scenario):
    """Refuse schedule entries that set no input or tunable parameter, or one a connection
    drives; convert a value given with a unit ("30 cm") to the variable's unit."""
    problems = []
    for number, change in enumerate(scenario.schedule, 1):
        component = system.components.get(change.component)
        variable = None
        if component is not None:
            variable = component.variables.get(change.variable)
        ok = variable is not None and (variable.causality == "input" or variable.variability == "tunable")
        if not ok:
            problems.append(f"{scenario.path}: schedule sets {change.component}.{change.variable}, "
                            "which is not an input or tunable parameter of any component")
        elif isinstance(change.value, str):
            try:
                change.value = convert(change.value, variable.unit, f"{scenario.path}: [[schedule]] #{number} value")
            except UnitError as error:
                problems.append(str(error))
    driven = driven_inputs(system)
    for change in scenario.schedule:
        if (change.component, change.variable) in driven:
            problems.append(f"{scenario.path}: schedule sets {change.component}.{change.variable}, "
                            "which a connection already drives")
    if problems:
        raise ScenarioError("; ".join(problems))


def record_list(system, scenario):
    """The ``(component, variable)`` pairs to record: the scenario's list, else every
    output and every scheduled variable; the metrics' signals in any case."""
    if scenario.record_variables is not None:
        variables = [tuple(v.split(".")) for v in scenario.record_variables]
    else:
        variables = [(name, v.name) for name, component in system.components.items()
                     for v in component.variables.values() if v.causality == "output"]
        for change in scenario.schedule:
            if (change.component, change.variable) not in variables:
                variables.append((change.component, change.variable))
    for metric in scenario.metrics:
        key = tuple(metric["signal"].split("."))
        if key not in variables:
            variables.append(key)
    unknown = [f"{c}.{v}" for c, v in variables if c not in system.components or
               v not in system.components[c].variables]
    if unknown:
        raise ScenarioError(f"{scenario.path}: cannot record {', '.join(unknown)}: no such variable")
    return variables


def check_plot_panels(system, scenario, panels):
    """Refuse a plot panel that names a signal this run does not record."""
    check_targets(system, scenario)  # a bad schedule entry refused as such, not as a signal it cannot record
    recorded = [f"{c}.{v}" for c, v in record_list(system, scenario)]
    for name in panels:
        if name not in recorded:
            raise ScenarioError(f"plot panel {name!r}: not recorded in this run{did_you_mean(name, recorded)}")


def late_changes(scenario):
    """One warning for each schedule entry at or after the stop time."""
    return [f"{scenario.path}: [[schedule]] #{i + 1} sets {c.component}.{c.variable} at t = {c.time:g} s, "
            f"at or after the stop time {scenario.stop_time:g} s: it is never applied"
            for i, c in enumerate(scenario.schedule) if c.time >= scenario.stop_time]
