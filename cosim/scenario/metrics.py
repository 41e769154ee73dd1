"""The metrics behind every reported number, each defined once, and the one table
of metric kinds that the scenario parser and the runner both read.

A new kind of metric is a function here and a row in :data:`KINDS`: its required
and optional arguments (what a scenario's ``[[metric]]`` may write besides
``name``, ``kind``, ``signal``, ``unit`` and ``scale``) and the reason it gives
when it comes out NaN. A new argument is a reader in :data:`ARGUMENT_READERS`.

Every function takes a time vector t (s) and a signal y (any unit) as numpy arrays.
"""
import math
from dataclasses import dataclass
from typing import Callable, Optional

from .. import readers
from ..errors import ScenarioError


def steady_rate(t, y, window):
    """Mean slope dy/dt over the window (t_start, t_end) after the transient: a
    least-squares line through the samples in the window (unit of y per s)."""
    import numpy as np
    mask = (t >= window[0]) & (t <= window[1])
    if mask.sum() < 2:
        raise ValueError(f"steady_rate: fewer than two samples in window {tuple(window)}")
    slope, _ = np.polyfit(t[mask], y[mask], 1)
    return float(slope)


def steady_value(t, y, window):
    """Mean of y over the window (t_start, t_end)."""
    import numpy as np
    mask = (t >= window[0]) & (t <= window[1])
    if not mask.any():
        raise ValueError(f"steady_value: no samples in window {tuple(window)}")
    return float(np.mean(y[mask]))


def _progress(t, y, t_command, target, either_way):
    """Samples after the command and their progress towards the target: 0 at the value
    y had at the command, 1 at the target. ``either_way``: the change counts in
    either direction (a 180 deg turn may go round either way)."""
    import numpy as np
    after = t >= t_command
    if not after.any():
        raise ValueError(f"no samples after the command at t = {t_command:g} s")
    start = y[after][0]
    change = target - start
    if abs(change) <= 1e-12 * max(1.0, abs(target)):
        raise ValueError("the signal is already at the target at the command")
    progress = (y[after] - start) / change
    if either_way:
        progress = np.abs(y[after] - start) / abs(change)
    return t[after], progress


def completion_time(t, y, t_command, target, fraction=0.9, either_way=False):
    """Time from the command at t_command until y first covers ``fraction`` of the
    change from its value at the command to ``target`` (s); NaN if it never does."""
    import numpy as np
    times, progress = _progress(t, y, t_command, target, either_way)
    reached = np.nonzero(progress >= fraction)[0]
    if reached.size == 0:
        return float("nan")
    return float(times[reached[0]] - t_command)


def overshoot(t, y, t_command, target, t_end=None, either_way=False):
    """Largest excursion beyond the target, as a fraction of the commanded change
    (0 for an approach from one side); NaN if the response never covers 90 % of it."""
    times, progress = _progress(t, y, t_command, target, either_way)
    if t_end is not None:
        progress = progress[times <= t_end]
    if progress.max() < 0.9:
        return float("nan")
    return float(max(0.0, progress.max() - 1.0))


def settling_error(t, y, target, window):
    """Largest |y - target| over the window (t_start, t_end)."""
    import numpy as np
    mask = (t >= window[0]) & (t <= window[1])
    if not mask.any():
        raise ValueError(f"settling_error: no samples in window {tuple(window)}")
    return float(np.max(np.abs(y[mask] - target)))


def mean_abs_error(t, y, reference, window):
    """Mean |y - reference| over the window; reference is an array like y."""
    import numpy as np
    mask = (t >= window[0]) & (t <= window[1])
    return float(np.mean(np.abs(y[mask] - reference[mask])))


def _in_window(t, y, window):
    """(t, y) inside the window (t_start, t_end), or all of them for no window."""
    if window is None:
        return t, y
    mask = (t >= window[0]) & (t <= window[1])
    return t[mask], y[mask]


def rms(t, y, window=None):
    """Root mean square of y over the window (the whole run without one), by sample."""
    import numpy as np
    _, y = _in_window(t, y, window)
    if y.size == 0:
        raise ValueError("rms: no samples" + (f" in window {tuple(window)}" if window else ""))
    return float(np.sqrt(np.mean(np.square(y))))


def max_abs(t, y, window=None):
    """Largest |y| over the window (the whole run without one)."""
    import numpy as np
    _, y = _in_window(t, y, window)
    if y.size == 0:
        raise ValueError("max_abs: no samples" + (f" in window {tuple(window)}" if window else ""))
    return float(np.max(np.abs(y)))


def final_value(t, y):
    """y at the end of the run."""
    return float(y[-1])


def leg_time(t, y, leg):
    """Time spent on leg ``leg`` (1, 2, ...) of a mission, y the count of waypoints reached:
    from the first sample with y >= leg - 1 (the run's start for leg 1) to the first with
    y >= leg (s); NaN if the leg's end is never reached."""
    import numpy as np
    started, ended = np.nonzero(y >= leg - 1)[0], np.nonzero(y >= leg)[0]
    if ended.size == 0 or started.size == 0:
        return float("nan")
    return float(t[ended[0]] - (t[0] if leg == 1 else t[started[0]]))


def _never_completed(metric, end):
    fraction = metric.get("fraction", 0.9)
    return f"never reached {100 * fraction:g} % of the change within {end - metric['t_command']:g} s of the command"


def _leg_not_flown(metric, end):
    return f"waypoint {metric['leg']} of the leg was not reached by t = {end:g} s"


def _never_near_the_target(metric, end):
    until = min(end, metric.get("t_end", end))
    return f"never reached 90 % of the change by t = {until:g} s, so no overshoot is defined"


@dataclass(frozen=True)
class MetricKind:
    """One kind of metric: its function, the arguments a scenario gives it, and why
    a NaN it returned is NaN (``(metric, end of the run in s) -> reason``)."""
    function: Callable
    required: frozenset
    optional: frozenset = frozenset()
    noted: frozenset = frozenset()  # written for the reader of the scenario; the function does not take them
    why_nan: Optional[Callable] = None

    @property
    def arguments(self):
        """Every key a scenario may give a metric of this kind, besides the common ones."""
        return self.required | self.optional | self.noted

    def value(self, metric, t, y, results=None):
        """The function on one recorded signal, with the metric's arguments; with ``while_below``
        = ["component.variable", value] only on the samples where that signal (read from
        ``results``) is below the value (a mission's samples until its last waypoint)."""
        if "while_below" in metric:
            signal, bound = metric["while_below"]
            running = results[signal] < bound
            t, y = t[running], y[running]
            if t.size == 0:
                raise ValueError(f"no samples while {signal} < {bound:g}")
        return self.function(t, y, **{key: metric[key] for key in self.required | self.optional if key in metric})


KINDS = {
    "completion_time": MetricKind(completion_time, frozenset({"t_command", "target"}),
                                  frozenset({"fraction", "either_way"}), frozenset({"start"}), _never_completed),
    "overshoot": MetricKind(overshoot, frozenset({"t_command", "target"}), frozenset({"t_end", "either_way"}),
                            frozenset({"start"}), _never_near_the_target),
    "steady_rate": MetricKind(steady_rate, frozenset({"window"})),
    "steady_value": MetricKind(steady_value, frozenset({"window"})),
    "settling_error": MetricKind(settling_error, frozenset({"target", "window"})),
    "rms": MetricKind(rms, frozenset(), frozenset({"window"}), frozenset({"while_below"})),
    "max_abs": MetricKind(max_abs, frozenset(), frozenset({"window"}), frozenset({"while_below"})),
    "final_value": MetricKind(final_value, frozenset(), noted=frozenset({"out_of"})),
    "leg_time": MetricKind(leg_time, frozenset({"leg"}), why_nan=_leg_not_flown),
}


def _fraction(where, value):
    value = readers.number(where, value)
    if not 0 < value <= 1:
        raise ScenarioError(f"{where} = {value!r} must lie in (0, 1]")
    return value


def _true_or_false(where, value):
    if not isinstance(value, bool):
        raise ScenarioError(f"{where} = {value!r} must be true or false")
    return value


def _number_or_variable(where, value):
    """A number, or the ``"component.variable"`` whose start value in the run it follows."""
    if isinstance(value, str):
        readers.variable_name(where, value)
        return value
    return readers.number(where, value)


def _leg(where, value):
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ScenarioError(f"{where} = {value!r} must be a whole number >= 1")
    return value


def _signal_bound(where, value):
    """["component.variable", number]: a recorded signal and a bound on it."""
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(f"{where} = {value!r} must be [\"component.variable\", number]")
    readers.variable_name(where, value[0])
    return [value[0], readers.number(where, value[1])]


def display(metric, value):
    """The value as the summary prints it: ``4/4`` for a count ``out_of`` a total,
    else three decimals and the unit."""
    if "out_of" in metric and math.isfinite(value):
        return f"{value:.0f}/{metric['out_of']}"
    return f"{value:.3f} {metric.get('unit', '')}".rstrip()


# the arguments that may name a variable instead of a number: the run's start value is taken
FOLLOWING = ("target", "start")

# every argument of any kind: (where, value) -> the checked value
ARGUMENT_READERS = {"t_command": readers.number, "target": _number_or_variable, "start": _number_or_variable,
                    "t_end": readers.number, "fraction": _fraction, "either_way": _true_or_false,
                    "window": readers.window, "leg": _leg, "while_below": _signal_bound, "out_of": _leg}


def for_run(metric, start_value):
    """The metric with each argument that names a variable (``target = "controller.z_com"``)
    replaced by that variable's start value in the run, ``start_value(key, where)``; the
    name it followed is kept as ``<argument>_follows``."""
    resolved = dict(metric)
    for argument in FOLLOWING:
        if isinstance(metric.get(argument), str):
            resolved[argument] = start_value(metric[argument], f"metric {metric['name']!r}: {argument}")
            resolved[f"{argument}_follows"] = metric[argument]
    return resolved


def _beyond_the_run(metric, end):
    """The reason of a NaN that any kind gives when its window or command lies past the end."""
    if "window" in metric and metric["window"][0] > end:
        a, b = metric["window"]
        return f"window {a:g}-{b:g} s lies beyond the end of the run at {end:g} s"
    if "t_command" in metric and metric["t_command"] >= end:
        return f"the command at t = {metric['t_command']:g} s lies beyond the end of the run at {end:g} s"
    return None


def why_nan(metric, t):
    """The reason a metric came out NaN, from its definition and the recorded times."""
    end = float(t[-1])
    rule = KINDS[metric["kind"]].why_nan
    return _beyond_the_run(metric, end) or (rule(metric, end) if rule else None)


def evaluate_metrics(scenario, results):
    """({metric name: value in the metric's display unit}, {name: why it is NaN})."""
    values, notes = {}, {}
    t = results["time"]
    for metric in scenario.metrics:
        name, y = metric["name"], results[metric["signal"]]
        try:
            values[name] = KINDS[metric["kind"]].value(metric, t, y, results) * metric.get("scale", 1.0)
        except ValueError as error:  # the run is too short for the metric's window, or the like
            values[name] = float("nan")
            notes[name] = str(error)
        note = why_nan(metric, t) if not math.isfinite(values[name]) else None
        if note:
            notes[name] = note
    return values, notes
