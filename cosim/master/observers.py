"""Observers: they receive the communication points and record, and change nothing.

:class:`Recorder` is the one the runs use (:func:`cosim.runner.runner.run`).
"""
import numpy as np


class Recorder:
    """Records variables every ``interval`` steps; ``results()`` returns a numpy
    structured array with a ``time`` column and ``comp.var`` columns. Values come
    from the exchange's slots where they are current, else with one getReal per
    component and record (:meth:`cosim.master.exchange.Exchange.reader`)."""

    def __init__(self, variables, interval=1):
        self.variables = list(variables)  # [(component, variable)]
        self.interval = max(1, int(interval))
        self.rows = []
        self._readers = None
        self._columns = None

    def record(self, execution, step_index, t):
        if step_index % self.interval:
            return
        if self._readers is None:
            self._bind(execution.exchange)
        row = [t]
        for read in self._readers:
            row += read()
        self.rows.append(row)  # columns grouped by component; results() restores the order

    def _bind(self, exchange):
        groups = {}
        for column, (component, variable) in enumerate(self.variables):
            groups.setdefault(component, []).append((column, variable))
        self._readers = [exchange.reader(component, [variable for _, variable in entries])
                         for component, entries in groups.items()]
        self._columns = [column for entries in groups.values() for column, _ in entries]

    def results(self):
        dtype = [("time", float)] + [(f"{c}.{v}", float) for c, v in self.variables]
        data = np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.variables) + 1)
        table = np.empty(len(self.rows), dtype=dtype)
        table["time"] = data[:, 0]
        for position, column in enumerate(self._columns or ()):
            table[dtype[column + 1][0]] = data[:, position + 1]
        return table
