"""The one progress reporter: a tqdm bar on stderr, only where stderr is a terminal.

A reporter is called as ``report(done, total)`` or ``report(done, total, label)``;
a new label (the paper's runs, then its sensitivity runs) starts a new bar.
"""
import sys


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


def progress_reporter(unit, enabled=True, initial=0):
    """A :class:`ProgressReporter`, or None when not ``enabled`` or stderr is not a terminal."""
    if not enabled or not sys.stderr.isatty():
        return None
    return ProgressReporter(unit, initial)
