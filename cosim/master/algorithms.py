"""The co-simulation algorithms: in which order the components step and when values move.

As in libcosim, the algorithm owns the transfer of values: at initialization
(:meth:`initialize`, then :meth:`start`) and at every step (:meth:`step`) it
decides when each component's inputs are set from the exchange and its outputs
read into it. It works on any ``execution`` whose ``exchange`` gives, per
component, the functions of (t, h) that transfer its inputs
(``transfer_function(name)``) and read its outputs (``read_function(name)``),
None where there is nothing to move, and ``snapshot()``, and whose
``step_function(name)`` steps it, with a ``start_time``: the master's
:class:`cosim.master.execution.Execution` and the in-process run of
:mod:`cosim.reports.pure_loop` alike, so that both exchange values the same way.
:meth:`setup` binds those functions once, in the order they run (the algorithm's
:meth:`sequence`): a step calls them one after another, with nothing looked up by
name; an execution that has ``compiled_step(sequence)`` (the master's, with its step
kernel: :mod:`cosim.master.kernel`) makes the same calls from C instead.

Stepping is at communication points t = t0 + n h (an integer step counter, never t += h).
"""
from .ordering import gauss_seidel_order

# Initialization repeats the exchange until two passes in a row leave the same values:
# a chain of k direct feedthroughs settles in k + 1 passes; the cap only ends a
# system that never settles (its values are then those of the last pass).
INITIALIZATION_PASSES = 20


def settle(exchange_pass):
    """Repeat ``exchange_pass()`` (one pass of the exchange, returning the values it
    leaves) until two passes in a row return the same values, at most
    :data:`INITIALIZATION_PASSES` times: the one rule of the initial values."""
    previous = None
    for _ in range(INITIALIZATION_PASSES):
        values = exchange_pass()
        if values == previous:
            return
        previous = values


class _Algorithm:
    """What both algorithms share: the order and the functions bound by :meth:`setup`,
    the initial values."""
    name = None
    order = None
    compiled = None

    def setup(self, execution):
        """Bind each component's transfer, step and read functions in the order of :meth:`sequence`
        (the step kernel's calls where the execution has it: ``compiled_step``)."""
        exchange = execution.exchange
        self._transfer = {name: exchange.transfer_function(name) for name in self.order}
        self._read = {name: exchange.read_function(name) for name in self.order}
        self._step = {name: execution.step_function(name) for name in self.order}
        functions, sequence = {"transfer": self._transfer, "step": self._step, "read": self._read}, self.sequence()
        self._plan = [functions[kind][name] for kind, name in sequence if functions[kind][name] is not None]
        compile_step = getattr(execution, "compiled_step", None)
        # the step kernel's function of (t, h) that makes the plan's calls (cosim.master.kernel), or None
        self.compiled = compile_step(sequence) if compile_step is not None else None

    def _each(self, functions):
        return [functions[name] for name in self.order]

    def initialize(self, execution):
        """In initialization mode: pass outputs to inputs in ``order`` until consistent."""
        t, snapshot = execution.start_time, execution.exchange.snapshot
        passes = [function for name in self.order for function in (self._transfer[name], self._read[name])
                  if function is not None]

        def exchange_pass():
            for function in passes:
                function(t, 0.0)
            return snapshot()
        settle(exchange_pass)

    def start(self, execution):
        """After initialization mode: read every component's initial outputs, then set every input."""
        t = execution.start_time
        for function in self._each(self._read) + self._each(self._transfer):
            if function is not None:
                function(t, 0.0)

    def step(self, execution, t, h):
        """One communication step from ``t`` by ``h``: the planned functions in turn."""
        if self.compiled is not None:
            self.compiled(t, h)
            return
        for function in self._plan:
            function(t, h)


class GaussSeidel(_Algorithm):
    """Step components one after another; each reads the newest outputs. The order:
    given, or derived from the connections and the declared output dependencies
    (:func:`cosim.master.ordering.gauss_seidel_order`)."""
    name = "gauss-seidel"

    def __init__(self, order=None):
        self.order = order

    def setup(self, execution):
        if self.order is None:
            self.order = gauss_seidel_order(execution.system, execution.slaves)
        super().setup(execution)

    def sequence(self):
        return [(kind, name) for name in self.order for kind in ("transfer", "step", "read")]


class Jacobi(_Algorithm):
    """Step every component from the outputs at t, then exchange (one-step delay)."""
    name = "jacobi"

    def setup(self, execution):
        self.order = list(execution.system.components)
        super().setup(execution)

    def sequence(self):
        return [(kind, name) for kind in ("transfer", "step", "read") for name in self.order]
