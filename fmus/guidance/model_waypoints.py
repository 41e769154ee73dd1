"""Waypoint guidance: lookahead-based line-of-sight (LOS) steering along straight legs
between 3-D waypoints, with a circle-of-acceptance switch and optional integral LOS
(Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed. 2021,
ch. 12, lookahead-based steering; the integral law of Borhaug, Pavlov and Pettersen,
IEEE CDC 2008).

Waypoints p_0 ... p_N (north, east, depth, speed); the active leg k runs from p_(k-1)
to p_k, its path-tangential angle pi_k = atan2(E_k - E_(k-1), N_k - N_(k-1)). From the
vehicle's position (x north, y east, m) on that leg::

    s = (x - N_(k-1)) cos pi_k + (y - E_(k-1)) sin pi_k      along-track distance
    e = -(x - N_(k-1)) sin pi_k + (y - E_(k-1)) cos pi_k     cross-track error (> 0: right of the leg)

    psi_cmd = pi_k - atan((e + sigma e_int) / Delta)         LOS (sigma = 0) or integral LOS
    de_int/dt = Delta e / (Delta^2 + (e + sigma e_int)^2)     (integral LOS; e_int = 0 at a switch)
    z_cmd = depth_k,  u_cmd = speed_k

Delta is the lookahead distance and sigma the integral gain (m/s). The leg switches
to k + 1 once the vehicle is inside the circle of acceptance of p_k,
(x - N_k)^2 + (y - E_k)^2 <= R^2 (horizontal distance). After p_N the vehicle hovers
(u_cmd = 0) at p_N's depth on the last leg's heading. Sampled every Ts and held (a
guidance computer's loop); the integral is advanced by the time between samples.

On a straight leg a vehicle that holds psi_cmd exactly at speed U in still water
closes on the leg as de/dt = -U e / sqrt(Delta^2 + e^2) (the kinematic closed form of
tests/test_guidance_physics.py); in a current V across the leg plain LOS settles at
e = Delta V / sqrt(U^2 - V^2), integral LOS at e = 0.
"""
import math
from pathlib import Path

from ..common.parameters import DEFAULT_SET, load_specs, resolve
from ..common.sampling import SampleClock

PARAMETER_FILE = Path(__file__).with_name("parameters_waypoints.json")
SPECS = load_specs(PARAMETER_FILE)

WAYPOINT_FIELDS = ("north", "east", "depth", "speed")  # m, m, m, m/s


def wrap_angle(angle):
    """Angle wrapped to (-pi, pi], rad."""
    return math.pi - (math.pi - angle) % (2.0 * math.pi)


def parse_waypoints(text):
    """``"N,E,D,U;N,E,D,U;..."`` (m, m, m, m/s; commas or spaces between the four numbers)
    -> tuple of (north, east, depth, speed) tuples; ValueError naming the row at fault."""
    rows = [row.strip() for row in str(text).split(";") if row.strip()]
    points = []
    for number, row in enumerate(rows, start=1):
        fields = row.replace(",", " ").split()
        if len(fields) != len(WAYPOINT_FIELDS):
            raise ValueError(f"waypoint {number} {row!r}: needs {len(WAYPOINT_FIELDS)} numbers "
                             f"({', '.join(WAYPOINT_FIELDS)})")
        try:
            values = tuple(float(field) for field in fields)
        except ValueError:
            raise ValueError(f"waypoint {number} {row!r}: not numbers") from None
        if not all(map(math.isfinite, values)):
            raise ValueError(f"waypoint {number} {row!r}: not finite")
        points.append(values)
    return tuple(points)


def format_waypoints(points):
    """The parameter text of ``points`` [(north, east, depth, speed)], exact (repr) numbers,
    without spaces (hosts that read a start value as space-separated tokens take it whole)."""
    return ";".join(",".join(repr(float(value)) for value in point) for point in points)


def mission_problem(points, max_depth, max_speed):
    """Why ``points`` is not a mission this vehicle can fly, as (waypoint number from 1 or
    None, field, reason), or None: fewer than two waypoints, a depth above the surface or
    below ``max_depth``, a speed outside (0, ``max_speed``], two successive waypoints at
    the same place (no leg between them)."""
    if len(points) < 2:
        return None, "waypoints", f"a mission needs at least 2 waypoints, not {len(points)}"
    for number, (north, east, depth, speed) in enumerate(points, start=1):
        if not 0.0 <= depth <= max_depth:
            return number, "depth", f"outside 0 ... {max_depth:g} m (the declared limit max_depth)"
        if not 0.0 < speed <= max_speed:
            return number, "speed", f"outside the vehicle's envelope (0, {max_speed:g}] m/s (max_speed)"
        if number > 1 and (north, east) == points[number - 2][:2]:
            return number, "east", f"the same north and east as waypoint {number - 1}: no leg between them"
    return None


def leg_errors(start, end, north, east):
    """(path angle pi_k in rad, along-track s in m, cross-track e in m) of the position
    (north, east) on the leg from ``start`` to ``end`` (waypoints, north and east first)."""
    path_angle = math.atan2(end[1] - start[1], end[0] - start[0])
    dn, de = north - start[0], east - start[1]
    cos_p, sin_p = math.cos(path_angle), math.sin(path_angle)
    return path_angle, dn * cos_p + de * sin_p, -dn * sin_p + de * cos_p


def los_heading(path_angle, cross_track, integral, lookahead, integral_gain):
    """psi_cmd = pi_k - atan((e + sigma e_int) / Delta), wrapped to (-pi, pi]."""
    return wrap_angle(path_angle - math.atan((cross_track + integral_gain * integral) / lookahead))


def integral_rate(cross_track, integral, lookahead, integral_gain):
    """de_int/dt of integral LOS, Delta e / (Delta^2 + (e + sigma e_int)^2): bounded, so the
    integral winds up slowly while the vehicle is far off the leg."""
    return lookahead * cross_track / (lookahead ** 2 + (cross_track + integral_gain * integral) ** 2)


class WaypointGuidance:
    """LOS guidance along the legs of ``waypoints``; parameters in ``parameters_waypoints.json``.
    Raises ValueError naming the parameter or waypoint at fault."""

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        self.params = p = resolve(self.specs, overrides, parameter_set)
        try:
            self.points = parse_waypoints(p["waypoints"])
        except ValueError as error:
            raise ValueError(f"parameter waypoints: {error}") from None
        problem = mission_problem(self.points, p["max_depth"], p["max_speed"])
        if problem:
            number, key, reason = problem
            if number is not None:
                value = self.points[number - 1][WAYPOINT_FIELDS.index(key)]
                reason = f"waypoint {number}: {key} = {value:g}: {reason}"
            raise ValueError(f"parameter waypoints: {reason}")
        self.clock = SampleClock()
        self.leg = 1                 # active leg: from points[leg - 1] to points[leg]
        self.integral = 0.0          # e_int of integral LOS, s (the unit that makes sigma e_int a length)
        self.last_sample = None      # time of the previous sample, s
        self.held = self._commands(*self.points[0][:2])

    @property
    def reached(self):
        """Waypoints reached after the first (the start of leg 1)."""
        return self.leg - 1

    @property
    def complete(self):
        return self.leg >= len(self.points)

    def _active_leg(self):
        last = min(self.leg, len(self.points) - 1)
        return self.points[last - 1], self.points[last]

    def _commands(self, north, east):
        """The outputs for the position (north, east) on the active leg, the state as it is."""
        start, end = self._active_leg()
        path_angle, _, cross = leg_errors(start, end, north, east)
        k = self.params
        if self.complete:  # hover at the last waypoint's depth, on the last leg's heading
            psi, speed = path_angle, 0.0
        else:
            psi, speed = los_heading(path_angle, cross, self.integral, k["lookahead"], k["integral_gain"]), end[3]
        return {"z_cmd": float(end[2]), "psi_cmd": float(psi), "u_cmd": float(speed), "guided": 1.0,
                "cross_track_error": float(cross), "waypoints_reached": float(self.reached)}

    def _switch_legs(self, north, east):
        """Take every waypoint whose circle of acceptance holds the vehicle (resets e_int)."""
        radius = self.params["acceptance_radius"]
        while not self.complete:
            end = self.points[self.leg]
            if (north - end[0]) ** 2 + (east - end[1]) ** 2 > radius ** 2:
                return
            self.leg += 1
            self.integral = 0.0

    def sample(self, t, north, east):
        """At a sample instant (every Ts from the first call): advance e_int over the time
        since the previous sample, switch legs, recompute the held commands."""
        if not self.clock.due(t, self.params["Ts"]):
            return self.held
        k = self.params
        if self.last_sample is not None and not self.complete and k["integral_gain"] != 0.0:
            cross = self.held["cross_track_error"]
            self.integral += (t - self.last_sample) * integral_rate(
                cross, self.integral, k["lookahead"], k["integral_gain"])
        self.last_sample = t
        self._switch_legs(north, east)
        self.held = self._commands(north, east)
        return self.held

    def outputs(self):
        return dict(self.held)
