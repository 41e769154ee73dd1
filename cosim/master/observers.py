"""Observers: they receive the communication points and record, and change nothing.

:class:`Recorder` is the one the runs use (:func:`cosim.runner.runner.run`).
"""
import tempfile

FLUSH_ROWS = 4096  # rows held in memory before they go to the recorder's file
IN_MEMORY_BYTES = 64 * 2**20  # results up to this size are read into memory; larger ones are mapped


class Recorder:
    """Records variables every ``interval`` steps; ``results()`` returns a numpy
    structured array with a ``time`` column and ``comp.var`` columns. Values come
    from the exchange's slots where they are current, else with one getReal per
    component and record (:meth:`cosim.master.exchange.Exchange.reader`).

    Rows stream to an unnamed temporary file (``$TMPDIR``, removed when closed) every
    FLUSH_ROWS rows, so a long run's memory stays bounded; ``results()`` reads them
    into memory up to IN_MEMORY_BYTES, and maps the file (read back lazily, page
    by page) beyond."""

    def __init__(self, variables, interval=1):
        self.variables = list(variables)  # [(component, variable)]
        self.interval = max(1, int(interval))
        self.count = 0
        self._pending = []
        self._file = None
        self._readers = None
        self._columns = None

    @property
    def dtype(self):
        import numpy as np
        return np.dtype([("time", float)] + [(f"{c}.{v}", float) for c, v in self.variables])

    def record(self, execution, step_index, t):
        if step_index % self.interval:
            return
        if self._readers is None:
            self._bind(execution.exchange)
            self._file = tempfile.TemporaryFile(prefix="uuv_cosim_rows_")
        row = [t]
        for read in self._readers:
            row += read()
        self._pending.append(row)  # columns grouped by component; _flush restores the order
        self.count += 1
        if len(self._pending) >= FLUSH_ROWS:
            self._flush()

    def _bind(self, exchange):
        groups = {}
        for column, (component, variable) in enumerate(self.variables):
            groups.setdefault(component, []).append((column, variable))
        self._readers = [exchange.reader(component, [variable for _, variable in entries])
                         for component, entries in groups.items()]
        self._columns = [column for entries in groups.values() for column, _ in entries]

    def _flush(self):
        import numpy as np
        if not self._pending:
            return
        grouped = np.array(self._pending, dtype=float).reshape(len(self._pending), len(self.variables) + 1)
        ordered = np.empty_like(grouped)
        ordered[:, 0] = grouped[:, 0]
        ordered[:, [column + 1 for column in self._columns or ()]] = grouped[:, 1:]
        ordered.tofile(self._file)
        self._pending.clear()

    def results(self):
        import numpy as np
        self._flush()
        dtype = self.dtype
        if self._file is None:
            return np.empty(0, dtype=dtype)
        self._file.flush()
        if self.count * dtype.itemsize <= IN_MEMORY_BYTES:
            self._file.seek(0)
            return np.fromfile(self._file, dtype=dtype, count=self.count)
        return np.memmap(self._file, dtype=dtype, mode="r", shape=(self.count,))
