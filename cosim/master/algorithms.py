"""The co-simulation algorithms: in which order the components step and when values move.

As in libcosim, the algorithm owns the transfer of values: at initialization
(:meth:`initialize`, then :meth:`start`) and at every step (:meth:`step`) it
decides when each component's inputs are set from the exchange and its outputs
read into it. It works on any ``execution`` with an ``exchange`` (with
``transfer_inputs(name)``, ``read_outputs(name, t)`` and ``snapshot()``), a
``do_step(name, t, h)`` and a ``start_time``: the master's
:class:`cosim.master.execution.Execution` and the in-process run of
:mod:`cosim.reports.pure_loop` alike, so that both exchange values the same way.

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
    """What both algorithms share: the order (set by :meth:`setup`) and the initial values."""
    name = None
    order = None

    def initialize(self, execution):
        """In initialization mode: pass outputs to inputs in ``order`` until consistent."""
        exchange, t = execution.exchange, execution.start_time

        def exchange_pass():
            for name in self.order:
                exchange.transfer_inputs(name)
                exchange.read_outputs(name, t)
            return exchange.snapshot()
        settle(exchange_pass)

    def start(self, execution):
        """After initialization mode: read every component's initial outputs, then set every input."""
        exchange, t = execution.exchange, execution.start_time
        for name in self.order:
            exchange.read_outputs(name, t)
        for name in self.order:
            exchange.transfer_inputs(name)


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

    def step(self, execution, t, h):
        exchange, do_step = execution.exchange, execution.do_step
        for name in self.order:
            exchange.transfer_inputs(name)
            do_step(name, t, h)
            exchange.read_outputs(name, t)


class Jacobi(_Algorithm):
    """Step every component from the outputs at t, then exchange (one-step delay)."""
    name = "jacobi"

    def setup(self, execution):
        self.order = list(execution.system.components)

    def step(self, execution, t, h):
        exchange, do_step = execution.exchange, execution.do_step
        for name in self.order:
            exchange.transfer_inputs(name)
        for name in self.order:
            do_step(name, t, h)
        for name in self.order:
            exchange.read_outputs(name, t)
