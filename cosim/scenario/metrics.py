"""The metrics behind every reported number, each defined once.

All take a time vector t (s) and a signal y (any unit) as numpy arrays.
"""
import numpy as np


def steady_rate(t, y, window):
    """Mean slope dy/dt over the window (t_start, t_end) after the transient: a
    least-squares line through the samples in the window (unit of y per s)."""
    mask = (t >= window[0]) & (t <= window[1])
    if mask.sum() < 2:
        raise ValueError(f"steady_rate: fewer than two samples in window {window}")
    slope, _ = np.polyfit(t[mask], y[mask], 1)
    return float(slope)


def steady_value(t, y, window):
    """Mean of y over the window (t_start, t_end)."""
    mask = (t >= window[0]) & (t <= window[1])
    if not mask.any():
        raise ValueError(f"steady_value: no samples in window {window}")
    return float(np.mean(y[mask]))


def _progress(t, y, t_command, target, either_way):
    """Samples after the command and their progress towards the target: 0 at the value
    y had at the command, 1 at the target. ``either_way``: the change counts in
    either direction (a 180 deg turn may go round either way)."""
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


def completion_time(t, y, t_command, target, fraction=0.9, either_way=False, **_):
    """Time from the command at t_command until y first covers ``fraction`` of the
    change from its value at the command to ``target`` (s); NaN if it never does."""
    times, progress = _progress(t, y, t_command, target, either_way)
    reached = np.nonzero(progress >= fraction)[0]
    if reached.size == 0:
        return float("nan")
    return float(times[reached[0]] - t_command)


def overshoot(t, y, t_command, target, t_end=None, either_way=False, **_):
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
    mask = (t >= window[0]) & (t <= window[1])
    if not mask.any():
        raise ValueError(f"settling_error: no samples in window {window}")
    return float(np.max(np.abs(y[mask] - target)))


def mean_abs_error(t, y, reference, window):
    """Mean |y - reference| over the window; reference is an array like y."""
    mask = (t >= window[0]) & (t <= window[1])
    return float(np.mean(np.abs(y[mask] - reference[mask])))
