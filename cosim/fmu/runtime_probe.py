"""Run one FMU's Python side as pythonfmu's binary would, then list every module it loaded.

Started by :mod:`cosim.fmu.runtime` as ``python -I -S runtime_probe.py RESOURCES FMI``, on
the interpreter an FMU will carry: the modules loaded by the end (interpreter start-up,
pythonfmu's Python side, the block's model, the FMI calls of a short run, an error path)
are the standard library the FMU needs. It imports nothing but ``sys`` before the FMU's
own code, so what it lists is what the FMU loaded. One line per module on stdout:
``name<TAB>origin<TAB>package`` (origin ``-`` for built-in and frozen modules).
"""
import sys

# the getter/setter a pythonfmu variable class is read and written with (FMI 2.0 and 3.0 names)
ACCESSORS = {"Real": "real", "Integer": "integer", "Boolean": "boolean", "String": "string",
             "Float64": "float64", "Int32": "int32", "Int64": "int64", "UInt64": "uint64",
             "Enumeration": "int64"}


def slave_class(module, fmi):
    base = sys.modules["pythonfmu3" if fmi == 3 else "pythonfmu"].Fmi3Slave if fmi == 3 \
        else sys.modules["pythonfmu"].Fmi2Slave
    for value in vars(module).values():
        if isinstance(value, type) and issubclass(value, base) and value.__module__ == module.__name__:
            return value
    raise SystemExit(f"runtime probe: {module.__name__} defines no slave class")


def attempt(call, *args):
    """Call like pythonfmu's binary: an exception is the FMU's error status, not the probe's end."""
    try:
        return call(*args)
    except Exception as error:  # noqa: BLE001  (every failure an FMU reports is a path to follow)
        print(f"runtime probe: {getattr(call, '__name__', call)}: {error!r}", file=sys.stderr)
        return None


def exercise(instance, fmi, step=0.01):
    """The FMI call sequence of a short co-simulation run, through the slave's Python methods."""
    if fmi == 2:
        attempt(instance.setup_experiment, 0.0, None, None)
    attempt(instance.enter_initialization_mode)
    attempt(instance.exit_initialization_mode)
    by_kind = {}
    for variable in instance.vars.values():
        kind = ACCESSORS.get(type(variable).__name__)
        if kind:
            by_kind.setdefault(kind, []).append(variable)
    time = 0.0
    for _ in range(3):
        for kind, variables in by_kind.items():
            references = [variable.value_reference for variable in variables]
            values = attempt(getattr(instance, f"get_{kind}"), references)
            writable = [(v.value_reference, value) for v, value in zip(variables, values or ())
                        if str(getattr(v, "causality", "")).rsplit(".", 1)[-1] in ("input", "parameter")]
            if writable:
                attempt(getattr(instance, f"set_{kind}"), *map(list, zip(*writable)))
        attempt(instance.do_step, time, step)
        time += step
    state = attempt(instance._get_fmu_state)
    if state is not None:
        attempt(instance._set_fmu_state, state)
    attempt(instance.do_step, time, -step)  # an error path: a step backwards
    attempt(instance._get_log_queue) if hasattr(instance, "_get_log_queue") else None
    attempt(instance.terminate)


def main(resources, fmi):
    sys.path.insert(0, resources)
    with open(f"{resources}/slavemodule.txt", encoding="utf-8") as file:
        entry = file.readline().strip()
    module = __import__(entry)
    instance = slave_class(module, fmi)(instance_name="runtime_probe", resources=resources, visible=False)
    exercise(instance, fmi)
    for name, loaded in sorted(sys.modules.items()):
        spec = getattr(loaded, "__spec__", None)
        origin = getattr(spec, "origin", None) or getattr(loaded, "__file__", None) or "-"
        if origin in ("built-in", "frozen"):
            origin = "-"
        package = "package" if getattr(spec, "submodule_search_locations", None) is not None else "module"
        print(f"{name}\t{origin}\t{package}")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]))
