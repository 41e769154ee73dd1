"""Observers: they receive the communication points and record, and change nothing.

:class:`Recorder` is the one the runs use (:func:`cosim.runner.runner.run`).
"""
import tempfile

FLUSH_ROWS = 4096  # rows held in memory before they go to the recorder's file
IN_MEMORY_BYTES = 64 * 2**20  # results up to this size are read into memory; larger ones are mapped


class Recorder:
    """Records variables every ``interval`` steps; ``results()`` returns a numpy
    structured array with a ``time`` column and ``comp.var`` columns. Each record is
    one row of a preallocated block, filled by the exchange
    (:meth:`cosim.master.exchange.Exchange.recording`: the slots copied whole, with
    one getReal per component for what they do not hold).

    Rows stream to an unnamed temporary file (``$TMPDIR``, removed when closed) every
    FLUSH_ROWS rows, so a long run's memory stays bounded; ``results()`` reads them
    into memory up to IN_MEMORY_BYTES, and maps the file (read back lazily, page
    by page) beyond."""

    def __init__(self, variables, interval=1):
        self.variables = list(variables)  # [(component, variable)]
        self.interval = max(1, int(interval))
        self.count = 0
        self._file = None
        self._fill = None
        self._block = self._times = self._columns = None
        self._rows = 0  # rows in the block, not yet in the file

    @property
    def dtype(self):
        import numpy as np
        return np.dtype([("time", float)] + [(f"{c}.{v}", float) for c, v in self.variables])

    def record(self, execution, step_index, t):
        if step_index % self.interval:
            return
        if self._fill is None:
            self._bind(execution.exchange)
        self._times[self._rows] = t
        self._fill(self._block[self._rows])
        self._rows += 1
        self.count += 1
        if self._rows == FLUSH_ROWS:
            self._flush()

    def _bind(self, exchange):
        import numpy as np

        width, columns, self._fill = exchange.recording(self.variables)
        self._block = np.zeros((FLUSH_ROWS, width))
        self._times = np.zeros(FLUSH_ROWS)
        self._columns = np.asarray(columns, dtype=np.intp)
        self._file = tempfile.TemporaryFile(prefix="uuv_cosim_rows_")

    def _flush(self):
        import numpy as np

        if not self._rows:
            return
        rows = self._rows
        ordered = np.empty((rows, len(self.variables) + 1))
        ordered[:, 0] = self._times[:rows]
        ordered[:, 1:] = self._block[:rows, self._columns]
        ordered.tofile(self._file)
        self._rows = 0

    def results(self):
        import numpy as np

        dtype = self.dtype
        if self._file is None:
            return np.empty(0, dtype=dtype)
        self._flush()
        self._file.flush()
        if self.count * dtype.itemsize <= IN_MEMORY_BYTES:
            self._file.seek(0)
            return np.fromfile(self._file, dtype=dtype, count=self.count)
        return np.memmap(self._file, dtype=dtype, mode="r", shape=(self.count,))
