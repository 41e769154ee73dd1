"""Sample-and-hold timing shared by the sampled blocks (sensors, controller)."""
import math


class SampleClock:
    """Sample instants on the grid t0 + k T, t0 the time of the first call.

    ``due(t, period)`` is True when t has reached the next instant (within
    1e-9 T, so float rounding of t does not skip a sample) and then moves to
    the first instant strictly after t: a communication step longer than T
    takes one sample, at its start, as the inputs are only known there.
    """

    def __init__(self):
        self.next = None

    def due(self, t, period):
        if self.next is None:
            self.next = t
        if t + 1e-9 * period < self.next:
            return False
        self.next += (math.floor((t - self.next) / period + 1e-9) + 1) * period
        return True
