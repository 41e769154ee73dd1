"""Manipulators: they change inputs and tunable parameters at communication points.

A scenario's ``[[schedule]]`` is a list of :class:`Change` events, applied by
:class:`Schedule`. Which communication point a change falls on is decided here
only (:meth:`Change.falls_on`, :meth:`Change.ramps_at`), for the FMU runs and
for :mod:`cosim.reports.pure_loop` alike.
"""
from dataclasses import dataclass


@dataclass
class Change:
    """Set ``component.variable`` at ``time`` (s); with ``ramp_duration`` > 0 move
    linearly from the value at ``time`` to ``value`` over that duration."""
    time: float
    component: str
    variable: str
    value: float
    ramp_duration: float = 0.0

    # A time is matched to the nearest communication point (half a step either way):
    # t = n h is rarely the decimal time written (1.1 s is not 110 * 0.01), and an
    # exact comparison would miss it or land a step late.
    def falls_on(self, t, h):
        """True if a step change is set at communication point ``t`` (step ``h``)."""
        return self.time - 0.5 * h <= t < self.time + 0.5 * h

    def ramps_at(self, t, h):
        """True if a ramp sets a value at communication point ``t`` (from its start to its end)."""
        return t + 0.5 * h >= self.time and t - 0.5 * h <= self.time + self.ramp_duration


class Schedule:
    """Applies :class:`Change` events at the communication points they fall on, through
    ``execution.value`` and ``execution.set_value``."""

    def __init__(self, changes=()):
        self.changes = sorted(changes, key=lambda c: c.time)
        self._ramp_start = {}

    def apply(self, execution, t, h):
        for change in self.changes:
            if change.ramp_duration > 0:
                if not change.ramps_at(t, h):
                    continue
                start = self._ramp_start.setdefault(
                    id(change), execution.value(change.component, change.variable))
                fraction = min(1.0, max(0.0, (t - change.time) / change.ramp_duration))
                execution.set_value(change.component, change.variable,
                                    start + fraction * (change.value - start))
            elif change.falls_on(t, h):
                execution.set_value(change.component, change.variable, change.value)
