"""Open-loop gait controller: the fin commands follow a schedule of steps and
ramps (parameter ``gait``), with the paper controller's interface.

The sensor inputs, the *_cmd inputs and the set points z_com, psi_com, u_com
are accepted and ignored, so the block drops into the same SSD. The schedule
is sampled every Ts and held, exactly as the paper controller samples its laws.

Schedule format (the String parameter ``gait``)::

    gait     = entry { ";" entry }                 empty entries are ignored
    entry    = TIME ":" assign { assign } [ "ramp" DURATION ]
    assign   = FIN "." QUANTITY "=" VALUE          spaces around "=" allowed
    FIN      = LF | LB | RF | RB | all
    QUANTITY = Phi (stroke bias, deg) | kappa (curvature, 1)
    VALUE    = a number; for kappa also "hover" (the parameter kappa_hover)

for example ``"0: all.kappa=0.18; 2: LF.kappa=0.4 LB.kappa=0.4 RF.kappa=0
RB.kappa=0; 10: all.Phi=45 ramp 2"``. TIME is the simulation time in s
(>= 0, entries in non-decreasing time order). An entry without ``ramp`` is a
step at TIME; with ``ramp DURATION`` (s, >= 0) every quantity it assigns
moves linearly, from the command that fin had at TIME to VALUE, reaching it
at TIME + DURATION. Values hold until changed. Within an entry the
assignments apply in order, so ``all.kappa=0.2 LF.kappa=0.4`` sets LF to 0.4
and the others to 0.2. Before the first entry Phi = 0 and kappa = kappa_hover.
Commands saturate as the paper controller's: |Phi| <= Phi_max, kappa in [0, 1].

A malformed schedule raises ValueError naming the parameter ``gait``, the
entry (its number and text) and why.
"""
import bisect
import math
from pathlib import Path

from ..common.parameters import DEFAULT_SET, load_specs
from .model import FIN_NAMES, Controller
from .model import SPECS as PAPER_SPECS

GAIT_FILE = Path(__file__).with_name("parameters_gait.json")
GAIT_SPECS = load_specs(GAIT_FILE)
SPECS = {**PAPER_SPECS, **GAIT_SPECS}
QUANTITIES = ("Phi", "kappa")
TARGETS = {**{fin: (i,) for i, fin in enumerate(FIN_NAMES)}, "all": tuple(range(len(FIN_NAMES)))}


class GaitError(ValueError):
    """A malformed ``gait`` schedule; the message names the entry and why."""


def _number(text, what):
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{what} {text!r} is not finite")
    return value


def parse_gait(text, kappa_hover):
    """``[(time, ramp, [(fin index, quantity, value), ...]), ...]`` of a schedule, in its order.

    Raises GaitError naming the entry and why.
    """
    entries = []
    previous_time = None
    pieces = [piece.strip() for piece in text.split(";")]
    for number, piece in enumerate(pieces, start=1):
        if not piece:
            continue
        try:
            entry = _parse_entry(piece, kappa_hover)
        except ValueError as error:
            raise GaitError(f"parameter gait: entry {number} {piece!r}: {error}") from None
        if previous_time is not None and entry[0] < previous_time:
            raise GaitError(f"parameter gait: entry {number} {piece!r}: time {entry[0]:g} s is before "
                            f"the previous entry's {previous_time:g} s (entries must be in time order)")
        previous_time = entry[0]
        entries.append(entry)
    return entries


def _parse_entry(piece, kappa_hover):
    if ":" not in piece:
        raise ValueError("expected 'TIME: FIN.QUANTITY=VALUE ...'")
    time_text, body = piece.split(":", 1)
    time = _number(time_text.strip(), "time")
    if time < 0:
        raise ValueError(f"time {time:g} s is negative")
    words = body.replace("=", " = ").split()  # "LF.kappa=0.4" and "LF.kappa = 0.4" alike
    assignments, ramp = [], 0.0
    i = 0
    while i < len(words):
        word = words[i]
        if word == "ramp":
            if i + 1 >= len(words):
                raise ValueError("'ramp' needs a duration in s")
            ramp = _number(words[i + 1], "ramp duration")
            if ramp < 0:
                raise ValueError(f"ramp duration {ramp:g} s is negative")
            if i + 2 < len(words):
                raise ValueError(f"unexpected {' '.join(words[i + 2:])!r} after the ramp (it ends the entry)")
            break
        if i + 2 >= len(words) or words[i + 1] != "=":
            raise ValueError(f"{word!r} is not an assignment FIN.QUANTITY=VALUE")
        target, _, quantity = word.partition(".")
        if target not in TARGETS:
            raise ValueError(f"unknown fin {target!r} in {word!r}; fins: {', '.join(TARGETS)}")
        if quantity not in QUANTITIES:
            raise ValueError(f"unknown quantity {quantity!r} in {word!r}; quantities: Phi (deg), kappa")
        value_text = words[i + 2]
        if quantity == "kappa" and value_text == "hover":
            value = kappa_hover
        else:
            value = _number(value_text, f"{word} value")
        assignments.extend((fin, quantity, value) for fin in TARGETS[target])
        i += 3
    if not assignments:
        raise ValueError("no assignment FIN.QUANTITY=VALUE")
    return time, ramp, assignments


class GaitSchedule:
    """The commanded Phi_bias and kappa of every fin as functions of time."""

    def __init__(self, entries, kappa_hover, phi_max, tolerance=0.0):
        self.tolerance = tolerance  # s: an entry counts from this much before its time (rounding of t)
        self.limits = {"Phi": (-phi_max, phi_max), "kappa": (0.0, 1.0)}
        self.initial = {"Phi": 0.0, "kappa": kappa_hover}
        # per channel (fin, quantity): segments (t0, v0, v1, duration) and their start times
        self.segments = {(f, q): [] for f in range(len(FIN_NAMES)) for q in QUANTITIES}
        self.starts = {key: [] for key in self.segments}
        for time, ramp, assignments in entries:
            for fin, quantity, value in assignments:
                key = (fin, quantity)
                start = self.value(fin, quantity, time, tolerance=0.0)  # the saturated command at that time
                self.segments[key].append((time, start, value, ramp))
                self.starts[key].append(time)

    def value(self, fin, quantity, t, tolerance=None):
        """The saturated command of one fin at time t (s)."""
        key = (fin, quantity)
        k = bisect.bisect_right(self.starts[key], t + (self.tolerance if tolerance is None else tolerance))
        if k == 0:
            raw = self.initial[quantity]
        else:
            t0, v0, v1, duration = self.segments[key][k - 1]
            raw = v1 if duration <= 0 else v0 + (v1 - v0) * min(1.0, max(0.0, t - t0) / duration)
        low, high = self.limits[quantity]
        return min(high, max(low, raw))

    def commands(self, t):
        """(Phi_bias, kappa) tuples for LF LB RF RB at time t."""
        return (tuple(self.value(f, "Phi", t) for f in range(len(FIN_NAMES))),
                tuple(self.value(f, "kappa", t) for f in range(len(FIN_NAMES))))


class GaitController(Controller):
    """Open-loop fin commands from the ``gait`` schedule; parameters in parameters.json and parameters_gait.json."""

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        super().__init__(parameter_set, **overrides)
        p = self.params
        # a sample instant a rounding error before an entry's time still sees the entry
        self.schedule = GaitSchedule(parse_gait(p["gait"], p["kappa_hover"]), p["kappa_hover"], p["Phi_max"],
                                     tolerance=1e-9 * p["Ts"])
        self.time = 0.0  # the time the next compute() evaluates the schedule at
        self.stroke_bias, self.curvature = self.schedule.commands(self.time)

    def compute(self, u):
        """The schedule's commands at ``self.time``; the inputs ``u`` are ignored."""
        return self.schedule.commands(self.time)

    def sample(self, t, u):
        self.time = t
        return super().sample(t, u)

