"""Every exception and warning of uuv-cosim, and the "did you mean" every refusal offers.

Bad input (refused before anything runs, exit status 2 on the CLI) is a
``ValueError``: :class:`ScenarioError`, :class:`SystemDescriptionError`,
:class:`VariantError`, :class:`OutputError`, :class:`UnitError`,
:class:`SweepError`. A run that started and stopped early is a
:class:`RunError` (exit status 1), holding what was recorded.
"""
import signal
from difflib import get_close_matches


def did_you_mean(name, candidates):
    """' (did you mean X?)' for the closest candidate, or ''."""
    match = get_close_matches(str(name), [str(c) for c in candidates], n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


class ScenarioError(ValueError):
    """A scenario (file, override or time setting) is refused before the run;
    the message names the file or flag, the key and the value at fault."""


class SystemDescriptionError(ValueError):
    """The system description is refused; ``problems`` lists every fault."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class VariantError(ValueError):
    """A variant choice is refused; the message lists every problem."""


class OutputError(ValueError):
    """An output folder or file cannot be written (checked before the run)."""


class UnitError(ValueError):
    """A value's unit cannot be read or does not fit the variable's."""


class SweepError(ValueError):
    """A sweep spec or its output folder is refused before anything runs."""


class RunError(RuntimeError):
    """A run stopped early; ``results`` holds what was recorded up to then."""

    def __init__(self, message, results=None):
        super().__init__(message)
        self.results = results


class Interrupted(RunError):
    """A run stopped on request (Ctrl-C, or SIGTERM or SIGHUP: ``signum``) at a
    communication point; ``time`` is where, ``results`` what was recorded up to then."""

    def __init__(self, time, results=None, signum=signal.SIGINT):
        by = "" if signum == signal.SIGINT else f" by {signal_name(signum)}"
        super().__init__(f"interrupted{by} at t = {time:g} s", results)
        self.time, self.signum = time, signum


# the signals that stop a run or a sweep at its next communication point, as Ctrl-C does
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))
# those of them a terminal's Ctrl-C does not send: a service manager's or a closed session's
TERMINATION_SIGNALS = tuple(signum for signum in STOP_SIGNALS if signum != signal.SIGINT)


def signal_name(signum):
    """"SIGTERM" for 15 (the number itself when the platform has no such signal)."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP outside a run's stepping (which stops at a communication
    point instead): unwinds like Ctrl-C, so that temporary folders are removed and
    no file is left half-written."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


class SweepInterrupted(RuntimeError):
    """Ctrl-C (or SIGTERM, SIGHUP: ``signum``) during a sweep: every finished row is kept (``result``)."""

    def __init__(self, result, signum=signal.SIGINT):
        super().__init__(f"sweep interrupted after {len(result.rows)} of {result.total} runs")
        self.result, self.signum = result, signum


class SweepStopped(RuntimeError):
    """A sweep stopped by what it runs on: a file that cannot be written (a full
    disk), a lost Dask scheduler. The message names the file or address and why;
    ``result`` holds every finished row, those already on disk in sweep.csv,
    which --resume finishes."""

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result


class AlgebraicLoopError(ValueError):
    """A cycle of direct feedthrough between connected variables."""


class ScenarioWarning(UserWarning):
    """Something in a scenario that runs but probably not as meant (a change after the stop time)."""


class PortabilityWarning(UserWarning):
    """An FMU was built that needs libpython preloaded by a host without Python."""



class BuildCacheWarning(UserWarning):
    """The build cache could not be used as it is (a damaged entry, a folder that cannot be
    written); the FMUs and the .ssp were built afresh."""
