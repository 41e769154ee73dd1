"""A run of one FMU that holds the whole system (``cosim.run(..., fmu=...)``,
``uuv-cosim run dive --fmu Gen2Uuv.fmu``): the scenario's start values, schedule,
metrics and outputs, as on the .ssp, on ``Gen2Uuv.fmu`` (``uuv-cosim build --system-fmu``)
or any co-simulation FMU whose variables are named ``component.variable``.

The FMU is the one component of the master's :class:`~cosim.master.execution.Execution`
(stepped alone: the blocks inside step in the container's own order). The runner's checks,
start values, recorder and schedule see it through :class:`FmuSystem`'s ``view``: a
component for each ``component.`` prefix of its variables, under the names a .ssp run
uses (``vehicle.depth``); :class:`FmuExecution` maps them back to the FMU's. A
container's blocks, read from its configuration, give the parameter sets (their values
for the blocks of ours it embeds, as the .ssp's .ssv files hold them), the variants
and the stepping order a run must match.
"""
import copy
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Optional

from ..catalog import PARAMETER_SETS, VARIANTS
from ..errors import ScenarioError, SystemDescriptionError, VariantError
from ..fmu.archive import fmu_archive_problem
from ..master.algorithms import GaussSeidel
from ..master.execution import Execution
from ..system.container import ContainerLayout, read_layout
from ..system.interface import read_description
from ..system.ssd import SSD_TEMPLATE, Component, System, parse_ssd
from ..system.ssv import ssv_file_name, write_ssv
from .checks import check_plot_panels
from .results import fmu_checksums

SETTABLE = ("parameter", "input")
UNFORMATTED = "%s"  # what fmpy's ctypes logger receives of the container's printf-style messages


@dataclass
class FmuSystem:
    """One FMU as a system: ``inner``, the FMU as the one component the master runs;
    ``view``, its variables under their components' names; ``layout``, a container's
    stepping (None for another FMU); ``variants``, {component: variant} of the blocks of
    ours a container embeds (another block by its model identifier)."""
    path: Path
    label: str
    inner: System
    view: System
    layout: Optional[ContainerLayout]
    variants: dict


def load_fmu_system(path, label, parameter_folder):
    """The :class:`FmuSystem` of the FMU at ``path`` (``label`` names it in messages,
    "--fmu Gen2Uuv.fmu"), the parameter sets of its blocks written into ``parameter_folder``;
    SystemDescriptionError in one line for a file that is not a co-simulation FMU."""
    path = Path(path)
    if not path.is_file():
        raise SystemDescriptionError([f"{label}: {'is a folder' if path.is_dir() else 'no such file'}"])
    problem = fmu_archive_problem(path)
    if problem:  # it names the file first ("X is not an FMU", "X: cannot read"): the label names it here
        raise SystemDescriptionError([f"{label}: {problem.replace(f'{path}: ', '').replace(f'{path} ', '')}"])
    md = read_description(path)
    if md.coSimulation is None:
        raise SystemDescriptionError([f"{label}: a model-exchange FMU; a run needs a co-simulation FMU"])
    instance = md.coSimulation.modelIdentifier
    inner = System(name=md.modelName, path=path, connections=[], components={instance: Component(
        name=instance, source=str(path), connectors={}, binding_sources=[], fmu_path=path, model_description=md)})
    layout = read_layout(path)
    identifiers = layout.blocks if layout is not None else {}
    view = System(name=md.modelName, path=path, connections=[], root=Path(parameter_folder),
                  components=_components(path, md, identifiers))
    variants = {}
    for name, component in view.components.items():
        recipe = _recipe(name, identifiers.get(name))
        variants[name] = recipe.variant if recipe is not None else identifiers.get(name, instance)
        if recipe is not None:
            component.binding_sources = _write_parameter_sets(parameter_folder, name, recipe, component.variables)
    return FmuSystem(path, label, inner, view, layout, variants)


def _components(path, md, identifiers):
    """{component: Component} of the FMU's ``component.variable`` variables, each a copy
    under its own name; a component's model identifier is its block's in a container."""
    grouped = {}
    for variable in md.modelVariables:
        component, dot, name = variable.name.partition(".")
        if dot and variable.causality not in ("local", "independent"):
            renamed = copy.copy(variable)
            renamed.name = name
            grouped.setdefault(component, []).append(renamed)
    # in the SSD's order, as a run of the .ssp records them (the container lists inputs first:
    # a block with none, such as the set-point guidance, would come last)
    ssd_order = list(parse_ssd(SSD_TEMPLATE).components)
    grouped = dict(sorted(grouped.items(), key=lambda item: (ssd_order.index(item[0]) if item[0] in ssd_order
                                                             else len(ssd_order))))
    return {component: Component(
        name=component, source=str(path), connectors={}, binding_sources=[], fmu_path=path,
        model_description=SimpleNamespace(
            modelVariables=variables, fmiVersion=md.fmiVersion, guid=md.guid,
            coSimulation=SimpleNamespace(modelIdentifier=identifiers.get(component,
                                                                         md.coSimulation.modelIdentifier))))
        for component, variables in grouped.items()}


def _recipe(component, identifier):
    return next((r for r in VARIANTS.get(component, {}).values() if r.identifier == identifier), None)


def _write_parameter_sets(folder, component, recipe, variables):
    """Write the component's .ssv file of every parameter set (what a .ssp holds for it), for
    the parameters the FMU exposes; returns its binding (the default set's file)."""
    specs = {name: spec for name, spec in recipe.specs().items() if name in variables}
    for set_name in PARAMETER_SETS:
        file_name = ssv_file_name(set_name, component)
        write_ssv(Path(folder) / file_name, Path(file_name).stem,
                  {name: spec.values[set_name] for name, spec in specs.items()}, specs)
    return [ssv_file_name(PARAMETER_SETS[0], component)]


def refuse_system_choices(fmu, scenario, ssp, use, fmi, names):
    """Refuse what chooses or builds a system besides the FMU: a .ssp, variants, FMI versions."""
    fmu = f"{names['fmu']} {fmu}"
    for given, name in ((ssp, "ssp"), (use, "use"), (fmi, "fmi")):
        if given:
            raise VariantError(f"{names[name]} cannot apply to {fmu}: the FMU is the whole system, built "
                               "already (uuv-cosim build --system-fmu takes --use and --fmi)")
    if scenario.use:
        raise VariantError(f"{scenario.path}: use = {scenario.use} cannot apply to {fmu}: its blocks are "
                           "inside it (uuv-cosim build --system-fmu --use ...)")


def check_scenario_on_fmu(system, scenario, names, given):
    """Refuse, in one line naming the FMU, the variable and the value, what the scenario sets
    or records that the FMU lacks; and a stepping the container cannot do: another algorithm
    or step than its own. ``given``: the run() arguments the caller gave (their names)."""
    for key, value in scenario.parameters.items():
        _check_settable(system, key, f"which {scenario.sources.get(key, 'overrides')} sets to {value!r}")
    for number, change in enumerate(scenario.schedule, 1):
        _check_settable(system, f"{change.component}.{change.variable}",
                        f"which {scenario.path} [[schedule]] #{number} sets to {change.value!r} "
                        f"at {change.time:g} s")
    signals = [(m["signal"], f"metric {m['name']!r}") for m in scenario.metrics]
    signals += [(v, "[record] variables") for v in scenario.record_variables or ()]
    for signal, reader in signals:
        if _variable(system, signal) is None:
            raise ScenarioError(f"{system.label}: has no variable {signal}, which {scenario.path} {reader} reads")
    layout = system.layout
    if layout is None:
        return
    if scenario.algorithm != layout.algorithm:
        where = names["algorithm"] if "algorithm" in given else f"{scenario.path}: algorithm"
        raise ScenarioError(f"{where} {scenario.algorithm}: {system.label} steps its blocks itself, "
                            f"{layout.algorithm} in the order {', '.join(layout.blocks)}; run the .ssp "
                            "(--ssp) for another algorithm")
    if abs(scenario.step_size - layout.step_size) > 1e-9 * layout.step_size:
        where = names["step_size"] if "step_size" in given else f"{scenario.path}: step_size"
        raise ScenarioError(f"{where} {scenario.step_size:g}: {system.label} steps its blocks every "
                            f"{layout.step_size:g} s, fixed when it was built; run it at that step, or the "
                            ".ssp (--ssp) at another")


def _variable(system, key):
    component, _, name = key.partition(".")
    return system.view.components[component].variables.get(name) if component in system.view.components else None


def _check_settable(system, key, what):
    variable = _variable(system, key)
    if variable is None:
        raise ScenarioError(f"{system.label}: has no parameter or input {key}, {what}")
    if variable.causality not in SETTABLE:
        raise ScenarioError(f"{system.label}: {key} is an {variable.causality}, not a parameter or input, {what}")


class FmuExecution:
    """The master's execution of the one FMU, seen as the runner sees a system's: ``system``
    is the view, and every (component, variable) goes to the FMU as ``component.variable``
    (start values, the schedule's changes, what the recorder reads)."""

    def __init__(self, system: FmuSystem):
        self.system = system.view
        self.instance = next(iter(system.inner.components))
        self.inner = Execution(system.inner, GaussSeidel(order=[self.instance]))
        self.exchange = _Renamed(self.inner.exchange, self.instance)
        self.observers, self.manipulators = [], []
        self._start_values = {}

    @property
    def slaves(self):
        return self.inner.slaves

    def request_stop(self):
        self.inner.request_stop()

    def clear_stop_request(self):
        self.inner.clear_stop_request()

    def instantiate(self):
        self.inner.instantiate()
        slave = self.slaves[self.instance]
        # The container's runtime sets its blocks' build-time start values as it enters initialization
        # (FMI 2.0: in fmi2SetupExperiment, 3.0: in fmi3EnterInitializationMode), over any value set
        # before: the run's start values follow those calls, in Initialization Mode, where FMI lets a
        # host set parameters too.
        entering = slave.initialization_calls
        slave.initialization_calls = lambda start_time: [*entering(start_time),
                                                         (self._set_start_values, "setting the start values")]

    def reset(self):
        self.inner.reset()

    def apply_parameters(self, values):
        """Keep {component: {variable: value}} to set in Initialization Mode (see :meth:`instantiate`)."""
        self._start_values = {f"{component}.{name}": value for component, assignments in values.items()
                              for name, value in assignments.items()}

    def _set_start_values(self):
        self.inner.apply_parameters({self.instance: self._start_values})

    def initialize(self):
        self.inner.initialize()

    def value(self, component, variable):
        return self.inner.value(self.instance, f"{component}.{variable}")

    def set_value(self, component, variable, value):
        self.inner.set_value(self.instance, f"{component}.{variable}", value)

    def run(self, stop_time, step_size, progress=None):
        """The master's run, its observers and manipulators handed this execution, not the inner one."""
        self.inner.observers[:] = [_Forwarded(self, observer) for observer in self.observers]
        self.inner.manipulators[:] = [_Forwarded(self, manipulator) for manipulator in self.manipulators]
        self.inner.run(stop_time, step_size, progress)

    def terminate(self):
        self.inner.terminate()


class _Renamed:
    """The exchange's recording under the view's names (all the recorder asks of it)."""

    def __init__(self, exchange, instance):
        self._exchange, self._instance = exchange, instance

    def recording(self, variables):
        return self._exchange.recording([(self._instance, f"{component}.{variable}")
                                         for component, variable in variables])


class _Forwarded:
    """An observer or manipulator of the view, called by the inner execution."""

    def __init__(self, outer, target):
        self._outer, self._target = outer, target

    def record(self, execution, step_index, t):
        self._target.record(self._outer, step_index, t)

    def apply(self, execution, t, h):
        self._target.apply(self._outer, t, h)


def run_on_fmu(fmu, scenario, execute, names, given, plot_panels, progress, space):
    """``execute`` (cosim.runner.runner.execute, handed in: it lives above this module) on the
    FMU at ``fmu``: (RunResult, the RunError that stopped it or None); the result's FMU is the
    one file, its variants the blocks inside."""
    label = f"{names['fmu']} {fmu}"
    with tempfile.TemporaryDirectory(prefix="uuv_cosim_fmu_run_") as tmp:
        system = load_fmu_system(fmu, label, tmp)
        check_scenario_on_fmu(system, scenario, names, given)
        if plot_panels:
            check_plot_panels(system.view, scenario, plot_panels)
        execution = FmuExecution(system)
        try:
            result, failure = execute(execution, scenario, progress=progress, space=space)
        finally:
            execution.terminate()
    result.fmus = fmu_checksums(system.inner)
    result.variants = system.variants
    result.warnings = [w for w in result.warnings if w != UNFORMATTED]
    return result, failure
