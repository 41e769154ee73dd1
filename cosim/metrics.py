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


def completion_time(t, y, t_command, start, target, fraction=0.9):
    """Time from the command at t_command until y first covers ``fraction`` of
    the commanded change from ``start`` to ``target`` (s); NaN if it never does."""
    change = target - start
    after = t >= t_command
    progress = (y[after] - start) / change
    reached = np.nonzero(progress >= fraction)[0]
    if reached.size == 0:
        return float("nan")
    return float(t[after][reached[0]] - t_command)


def overshoot(t, y, t_command, start, target, t_end=None):
    """Largest excursion beyond the target, as a fraction of the commanded change."""
    change = target - start
    mask = (t >= t_command) if t_end is None else (t >= t_command) & (t <= t_end)
    if not mask.any():
        raise ValueError("overshoot: no samples after the command")
    beyond = (y[mask] - target) / change
    return float(max(0.0, beyond.max()))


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
