"""``uuv-cosim show BLOCK|BLOCK=VARIANT|FILE.fmu|SCENARIO|SWEEP``: what a block's FMU
exposes (every parameter, input and output with unit, range, Gen2 and Gen1 defaults and
source), what a scenario does, or what a sweep runs."""
from pathlib import Path

from .. import readers
from ..catalog import DEFAULT_VARIANTS, PARAMETER_SETS, VARIANTS
from ..errors import ScenarioError, SweepError, did_you_mean
from ..fmu.archive import fmu_archive_problem
from ..quantities import format_range
from ..scenario.definition import builtin_names, load, nominal, resolve_path
from ..study.expansion import expand
from ..study.spec import builtin_specs, load_spec, resolve_spec


def _value(value):
    return f"{value:g}" if isinstance(value, float) else repr(value) if isinstance(value, str) else str(value)


def describe_block(block, variant=None):
    """The text for one block variant (the default when ``variant`` is None)."""
    variant = variant or DEFAULT_VARIANTS[block]
    recipe = VARIANTS[block][variant]
    slave = recipe.slave_class()
    lines = [f"{block} = {variant} ({recipe.identifier}.fmu): {slave.description}",
             "", "parameters (set with --set " + block + ".NAME=VALUE, a unit allowed: \"3 deg/cm\"):",
             f"  {'name':16s} {'unit':12s} {'range':18s} " + " ".join(f"{s:>12s}" for s in PARAMETER_SETS)
             + "  description; source"]
    for name, spec in slave.specs.items():
        values = " ".join(f"{_value(spec.values.get(s, spec.default)):>12s}" for s in PARAMETER_SETS)
        source = spec.sources.get(PARAMETER_SETS[0], "")
        lines.append(f"  {name:16s} {spec.unit or '1':12s} {format_range(spec):18s} {values}  "
                     f"{spec.description}; {source}")
    for kind, ports in (("inputs", slave.inputs), ("outputs", slave.outputs)):
        lines += ["", f"{kind}:"]
        for port in ports:
            depends = f" (depends at once on {', '.join(port.depends_on)})" if port.depends_on else ""
            lines.append(f"  {port.name:16s} {port.unit or '1':12s} {port.description}{depends}")
    return "\n".join(lines)


def describe_scenario(name):
    scenario = nominal(load(name))
    lines = [f"scenario {scenario.name} ({scenario.path}): {scenario.description}",
             f"  parameter set {scenario.parameter_set}, stop {scenario.stop_time:g} s, "
             f"step {scenario.step_size:g} s, {scenario.algorithm}",
             f"  variants: {' '.join(f'{b}={v}' for b, v in scenario.use.items()) or 'default'}"]
    lines += [f"  start value {key} = {_value(value)}" for key, value in scenario.parameters.items()]
    for change in scenario.schedule:
        ramp = f" over {change.ramp_duration:g} s" if change.ramp_duration else ""
        lines.append(f"  at t = {change.time:g} s set {change.component}.{change.variable} = "
                     f"{_value(change.value)}{ramp}")
    for metric in scenario.metrics:
        arguments = ", ".join(f"{k} = {_value(v) if not isinstance(v, list) else v}"
                              + (f" (start value of {metric[k + '_follows']})" if k + "_follows" in metric else "")
                              for k, v in metric.items()
                              if k not in ("name", "kind", "signal", "unit") and not k.endswith("_follows"))
        lines.append(f"  metric {metric['name']!r}: {metric['kind']} of {metric['signal']} ({arguments})")
    return "\n".join(lines)


def sweep_description(spec):
    """What a sweep spec says of itself: its leading comment lines, joined."""
    lines = []
    for line in spec.text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    return " ".join(lines) or f"a sweep of scenario {spec.scenario}"


def describe_sweep(name):
    """What a sweep spec runs: its scenario, its axes or draws, how many runs, which metrics."""
    spec = load_spec(name)
    lines = [f"sweep {spec.path.stem} ({spec.path}): {sweep_description(spec)}",
             f"  scenario {spec.scenario}" + (f", stop {spec.stop_time:g} s" if spec.stop_time else "")
             + f", {len(expand(spec))} runs (uuv-cosim sweep {spec.path.stem} --out DIR)"]
    lines += [f"  start value {key} = {_value(value)} in every run" for key, value in spec.parameters.items()]
    lines += [f"  grid {key} = {', '.join(_value(v) for v in values)}" for key, values in spec.grid.items()]
    if spec.random:
        lines.append(f"  {spec.n_random} random draws ({spec.sampling}, seed {spec.random_seed}):")
        lines += [f"    {key} {draw.kind} {draw.arguments}{' (a factor on the value)' if draw.relative else ''}"
                  for key, draw in spec.random.items()]
    if spec.seeds:
        lines.append(f"  seeds {', '.join(str(s) for s in spec.seeds)}")
    if spec.use != [{}]:
        lines.append("  variants " + "; ".join(" ".join(f"{b}={v}" for b, v in u.items()) or "default"
                                               for u in spec.use))
    lines.append(f"  metrics: {', '.join(spec.metrics) if spec.metrics else 'every metric of the scenario'}")
    return "\n".join(lines)


def describe_fmu(path):
    """The text for an FMU file (ours or anyone's): what its model description declares."""
    from fmpy import read_model_description
    problem = fmu_archive_problem(path)
    if problem:
        raise ScenarioError(f"show {path}: {problem}")
    md = read_model_description(str(path), validate=False)
    lines = [f"{Path(path).name}: {md.modelName}, FMI {md.fmiVersion} co-simulation"
             + (f": {md.description}" if md.description else "")]
    for causality in ("parameter", "input", "output"):
        variables = [v for v in md.modelVariables if v.causality == causality]
        lines += ["", f"{causality}s:"] if variables else []
        for v in variables:
            bounds = f"[{v.min if v.min is not None else '-inf'}, {v.max if v.max is not None else 'inf'}]" \
                if v.min is not None or v.max is not None else "-"
            start = "" if v.start is None else str(v.start)
            lines.append(f"  {v.name:16s} {v.unit or '1':12s} {bounds:18s} {start:>12s}  {v.description or ''}")
    return "\n".join(lines)


def describe(name):
    """``vehicle``, ``fins=flapping``, an .fmu file, or a scenario name or file."""
    if name.endswith(".fmu") and Path(name).is_file():
        return describe_fmu(name)
    block, _, variant = name.partition("=")
    if block in VARIANTS:
        if variant and variant not in VARIANTS[block]:
            raise ScenarioError(f"show {name}: no {block} variant {variant!r}{did_you_mean(variant, VARIANTS[block])}"
                                f"; {block} variants: {', '.join(VARIANTS[block])}")
        return describe_block(block, variant or None)
    if name in builtin_specs() or (name.endswith(".toml") and Path(name).is_file() and _is_sweep(name)):
        return describe_sweep(name)
    try:
        resolve_path(name)
    except ScenarioError:
        known = list(VARIANTS) + builtin_names() + builtin_specs()
        raise ScenarioError(f"show {name}: not a block ({', '.join(VARIANTS)}), a scenario nor a sweep"
                            f"{did_you_mean(name, known)} (scenarios: {', '.join(builtin_names())}; "
                            f"sweeps: {', '.join(builtin_specs())})") from None
    return describe_scenario(name)


def _is_sweep(path):
    """A .toml file that names a scenario is a sweep spec (a scenario file has a stop_time and no scenario)."""
    try:
        resolve_spec(path)
        return "scenario" in readers.read_toml(Path(path))[0]
    except (ScenarioError, SweepError):
        return False



def add_arguments(parser):
    parser.add_argument("name", help="vehicle, fins, sensors, controller, environment, BLOCK=VARIANT, FILE.fmu, "
                                     "a scenario or a sweep")


def run(args):
    print(describe(args.name))
    return 0
