"""The master's hold on one FMU instance: fmpy's FMU2Slave (FMI 2.0) or FMU3Slave (FMI 3.0).

A :class:`Slave` knows its variables by name, keeps the FMU's log, and is the
only place that judges the outcome of an FMI call (:meth:`Slave.check`): the
exchange's calls go through :meth:`Slave.transfer` and :meth:`Slave.stepper`
(straight through ctypes, the hot path), every other call through
:meth:`Slave.call` (fmpy's wrappers). A
failed call raises :class:`cosim.errors.RunError` naming the component, what
was being done and the FMU's own message, and marks the instance failed so
that :meth:`cosim.master.execution.Execution.terminate` frees it safely.
"""
from ctypes import byref, c_double, c_int, c_long, c_size_t, c_void_p, cast
from typing import List, Tuple

from ..errors import RunError


class Slave:
    """One FMI 2.0 FMU instance: value references by name, checked calls, its log.

    The exchange's FMI functions ("getReal", "setReal", "doStep"; their C names in
    ``FUNCTION_NAMES``) are called straight through ctypes, bound to the instance and
    to their arguments once (:meth:`transfer`, :meth:`stepper`), each call checked.
    :class:`Slave3` is the FMI 3.0 one.
    """
    FUNCTION_NAMES = {"getReal": "fmi2GetReal", "setReal": "fmi2SetReal", "doStep": "fmi2DoStep"}
    # variable type -> (fmpy getter, fmpy setter, Python type of a value)
    ACCESSORS = {"Real": ("getReal", "setReal", float), "Integer": ("getInteger", "setInteger", int),
                 "Boolean": ("getBoolean", "setBoolean", bool), "String": ("getString", "setString", str)}

    def __init__(self, component, unzip_dir):
        md = component.model_description
        self.name = component.name
        self.model_description = md
        self.variables = component.variables
        self.log: List[Tuple[int, str]] = []
        self.log_count = c_long(0)  # entries logged since instantiation, for the step kernel to see
        self.failed = None  # "error" (only fmi2FreeInstance may follow) or "fatal" (nothing may)
        self.fmu = self._make_fmu(md, unzip_dir, component.name)
        self._logger_ref = None
        self.dependencies = {}
        for unknown in md.outputs:
            deps = unknown.dependencies
            names = None if deps is None else [d.name for d in deps]
            self.dependencies[unknown.variable.name] = names

    def _make_fmu(self, md, unzip_dir, instance_name):
        from fmpy.fmi2 import FMU2Slave
        return FMU2Slave(guid=md.guid, unzipDirectory=unzip_dir,
                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)

    def instantiate(self):
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            fmi2True,
        )
        def logger(component_environment, instance_name, status, category, message):
            self._logged(status, message)

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._logger_ref = callbacks  # ctypes callbacks must outlive the instance
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        self._bind_functions()
        true, step, instance = c_int(fmi2True), self._functions["doStep"], self._instance
        self._step = lambda t, h: step(instance, c_double(t), c_double(h), true)

    def _logged(self, status, message):
        """What the FMU's logger callback received (``message``: bytes or None), into the log."""
        self.log.append((status, message.decode(errors="replace") if message else ""))
        self.log_count.value += 1

    def _bind_functions(self):
        """The library's exchange functions without fmpy's argtypes, to be called with ctypes
        objects of the C types (half the cost of a call that converts each argument)."""
        self._instance = c_void_p(self.fmu.component)
        self._functions = {kind: self.fmu.dll[c_name] for kind, c_name in self.FUNCTION_NAMES.items()}

    def _transfer_arguments(self, vrs, values):
        return self._instance, vrs, c_size_t(len(vrs)), values

    FMI_VERSION = 2

    def kernel_functions(self):
        """(instance, {kind: the address of its FMI function}) for the step kernel
        (:mod:`cosim.master.kernel`), which calls them as FMI :attr:`FMI_VERSION`'s; None
        where its calls stay in Python."""
        addresses = {kind: cast(function, c_void_p).value for kind, function in self._functions.items()}
        return self._instance.value, addresses

    def initialization_calls(self, start_time):
        """[(function, what)] that enter initialization mode at ``start_time``."""
        return [(lambda: self.fmu.setupExperiment(startTime=start_time), "setupExperiment"),
                (self.fmu.enterInitializationMode, "enterInitializationMode")]

    def vr(self, name):
        return self.variables[name].valueReference

    def set_value(self, name, value):
        variable = self.variables[name]
        access = self.ACCESSORS.get(variable.type)
        if access is None:
            raise ValueError(f"{self.name}.{name}: type {variable.type} cannot be set")
        _, setter, cast = access
        getattr(self.fmu, setter)([variable.valueReference], [cast(value)])

    def get_value(self, name):
        variable = self.variables[name]
        getter = self.ACCESSORS[variable.type][0]
        value = getattr(self.fmu, getter)([variable.valueReference])[0]
        return value.decode("utf-8") if isinstance(value, bytes) else value

    def last_error(self):
        """The most recent error or fatal message the FMU logged, or ''."""
        from fmpy.fmi2 import fmi2Error
        for status, message in reversed(self.log):
            if status >= fmi2Error:
                return message
        return ""

    # -- the outcome of a call -------------------------------------------------
    def transfer(self, kind, vrs, values, checked=True):
        """A function of no arguments that gets ("getReal") the Real values of the value
        references ``vrs`` (a ctypes array) into ``values`` (one of doubles as long), or sets
        ("setReal") them from it, and returns the status; each call checked (:meth:`check`)
        unless ``checked`` is False (a caller that judges the status itself)."""
        from fmpy.fmi2 import fmi2Warning
        function, arguments = self._functions[kind], self._transfer_arguments(vrs, values)
        if not checked:
            return lambda: function(*arguments)
        log, check, c_name = self.log, self.check, self.FUNCTION_NAMES[kind]

        def call():
            seen = len(log)
            status = function(*arguments)
            if status > fmi2Warning or len(log) > seen:  # fmi3Warning alike; check() finds out which
                check(seen, kind, status=status, function=c_name)
            return status
        return call

    def stepper(self, checked=True):
        """A function of (t, h) that steps the instance from ``t`` by ``h`` and returns the
        status, checked as :meth:`transfer`'s calls are."""
        from fmpy.fmi2 import fmi2Warning
        if not checked:
            return self._step
        step, log, check, c_name = self._step, self.log, self.check, self.FUNCTION_NAMES["doStep"]

        def call(t, h):
            seen = len(log)
            status = step(t, h)
            if status > fmi2Warning or len(log) > seen:
                check(seen, f"doStep at t = {t:g} s", status=status, function=c_name)
            return status
        return call

    def call(self, function, what, *args):
        """``function(*args)``, one of fmpy's wrappers (they raise on a status above warning),
        its outcome checked (:meth:`check`); ``what`` names the call in a message."""
        seen = len(self.log)
        try:
            result = function(*args)
        except Exception as error:
            self.check(seen, what, error=error)  # raises
        if len(self.log) > seen:
            self.check(seen, what)
        return result

    def check(self, seen, what, status=0, function=None, error=None):  # 0: fmi2OK
        """The one rule for a call's outcome: raise RunError if it failed (a status above
        warning, or the ``error`` fmpy raised for one: then with the FMU's own last error
        message if it logged one) or if the FMU logged an error since log entry ``seen``
        yet returned (pythonfmu cannot return fmi2Error); warnings pass."""
        from fmpy.fmi1 import FMICallException
        from fmpy.fmi2 import fmi2Error, fmi2Fatal, fmi2Warning
        if error is None and status > fmi2Warning:
            error = FMICallException(function=function, status=status)
        if error is not None:
            self.failed = "fatal" if getattr(error, "status", fmi2Fatal) >= fmi2Fatal else "error"
            raise RunError(f"component {self.name}: {what} failed: {self.last_error() or error}") from error
        errors = [message for level, message in self.log[seen:] if level >= fmi2Error]
        if errors:
            self.failed = "error"
            raise RunError(f"component {self.name}: {what} failed: {errors[0]}")


class Slave3(Slave):
    """One FMI 3.0 co-simulation FMU instance (fmpy's FMU3Slave), the same interface as
    :class:`Slave`. Variable types come as the SSP connector types (Real is Float64,
    Integer is Int32: :func:`cosim.system.interface.read_description`)."""
    FUNCTION_NAMES = {"getReal": "fmi3GetFloat64", "setReal": "fmi3SetFloat64", "doStep": "fmi3DoStep"}
    ACCESSORS = {"Real": ("getFloat64", "setFloat64", float), "Integer": ("getInt32", "setInt32", int),
                 "Boolean": ("getBoolean", "setBoolean", bool), "String": ("getString", "setString", str)}

    def _make_fmu(self, md, unzip_dir, instance_name):
        from fmpy.fmi3 import FMU3Slave
        return FMU3Slave(guid=md.guid, unzipDirectory=unzip_dir,
                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)

    def instantiate(self):
        from fmpy.fmi2 import fmi2Warning
        from fmpy.fmi3 import fmi3Boolean, fmi3Float64
        def log_message(instance_environment, status, category, message):
            self._logged(status, message)

        self.fmu.instantiate(loggingOn=True, logMessage=log_message)  # fmpy keeps the callback alive
        self._bind_functions()
        step, instance = self._functions["doStep"], self._instance
        flags = [fmi3Boolean() for _ in range(3)]  # eventHandlingNeeded, terminateSimulation, earlyReturn
        references = [byref(flag) for flag in flags]
        last_time = fmi3Float64()
        last_time_reference, no_set_prior = byref(last_time), fmi3Boolean(True)

        def do_step(t, h):
            status = step(instance, c_double(t), c_double(h), no_set_prior, *references, last_time_reference)
            if flags[1].value and status <= fmi2Warning:  # the FMU ends the simulation: stop as on an error
                return self.terminated(last_time.value)
            return status

        self._step = do_step

    def terminated(self, last_time):
        """After an fmi3DoStep that asked to terminate the simulation (terminateSimulation): the
        status to judge it by, fmi3Error, with the reason in the log."""
        from fmpy.fmi3 import fmi3Error
        self.log.append((fmi3Error, f"asked to terminate the simulation (terminateSimulation) at t = {last_time:g} s"))
        return fmi3Error

    def _transfer_arguments(self, vrs, values):
        n = c_size_t(len(vrs))
        return self._instance, vrs, n, values, n

    FMI_VERSION = 3

    def initialization_calls(self, start_time):
        return [(lambda: self.fmu.enterInitializationMode(startTime=start_time), "enterInitializationMode")]


def make_slave(component, unzip_dir):
    """The :class:`Slave` (FMI 2.0) or :class:`Slave3` (FMI 3.0) of a component's FMU."""
    is_fmi3 = component.model_description.fmiVersion.startswith("3.")
    return (Slave3 if is_fmi3 else Slave)(component, unzip_dir)
