"""The one progress reporter: a tqdm bar on stderr where stderr is a terminal; else, when
asked (a long sweep into a log file), a plain line every tenth of the work or every
:data:`LINE_INTERVAL_S` seconds.

A reporter is called as ``report(done, total)`` or ``report(done, total, label)``;
a new label (the paper's runs, then its sensitivity runs) starts a new bar.
"""
import sys
import time

LINE_INTERVAL_S = 30.0   # the longest a log goes without a progress line
LINES_PER_TOTAL = 10     # and a line at every tenth of the work


class ProgressReporter:
    """callable(done, total, label=""): moves a tqdm bar to ``done`` of ``total``."""

    def __init__(self, unit, initial=0):
        self.unit = unit
        self.initial = initial
        self.postfix = {}
        self._bar = None
        self._label = None

    def __call__(self, done, total, label=""):
        if self._bar is None or label != self._label:
            self.close()
            from tqdm import tqdm  # only a terminal run pays for the import
            self._bar = tqdm(total=total, initial=min(self.initial, total), unit=self.unit, desc=label or None,
                             file=sys.stderr, dynamic_ncols=True, mininterval=0.25)
            self._label = label
            self.initial = 0
        if done > self._bar.n:
            self._bar.update(done - self._bar.n)
            if self.postfix:
                self._bar.set_postfix(self.postfix, refresh=False)
        if done >= total:
            self.close()

    def close(self):
        if self._bar is not None:
            self._bar.close()
            self._bar = None


class LineReporter:
    """callable(done, total, label=""): ``run 20/200 (10 %), 1 failed, 41 s`` on stderr at every
    tenth of ``total`` and at least every LINE_INTERVAL_S seconds, for a log, not a terminal."""

    def __init__(self, unit, initial=0):
        self.unit = unit
        self.postfix = {}
        self._started = time.monotonic()
        self._last_line = self._started
        self._last_done = initial

    def __call__(self, done, total, label=""):
        now = time.monotonic()
        step = max(1, total // LINES_PER_TOTAL)
        if done // step > self._last_done // step or now - self._last_line >= LINE_INTERVAL_S or done >= total:
            extra = "".join(f", {value} {key}" for key, value in self.postfix.items())
            print(f"{label + ': ' if label else ''}{self.unit} {done}/{total} ({100 * done / max(total, 1):.0f} %)"
                  f"{extra}, {now - self._started:.0f} s", file=sys.stderr, flush=True)
            self._last_line, self._last_done = now, done

    def close(self):
        pass


def progress_reporter(unit, enabled=True, initial=0, lines_when_piped=False):
    """A :class:`ProgressReporter` on a terminal; where stderr is not one, a :class:`LineReporter`
    if ``lines_when_piped``, else None; None when not ``enabled``."""
    if not enabled:
        return None
    if not sys.stderr.isatty():
        return LineReporter(unit, initial) if lines_when_piped else None
    return ProgressReporter(unit, initial)
