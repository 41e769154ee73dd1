"""Missions: the waypoints the waypoint guidance flies, from a scenario's ``[[waypoint]]``
tables or from the Python API (``cosim.run(..., waypoints=[...])``), checked before the run.

A waypoint is a table (or a dict) with ``north``, ``east``, ``depth`` (m) and ``speed``
(m/s), each a number in those units or a text with its own unit ("50 cm", "1 knot"),
or, from Python, a 4-sequence in SI. A mission chooses the waypoint guidance
(``use.guidance = "waypoints"`` unless the scenario names another guidance), sets its
``waypoints`` parameter and adds the metrics a mission engineer reads: cross-track
error RMS and max while the mission runs, the time of each leg, the waypoints reached.
"""
from fmus.guidance.model_waypoints import WAYPOINT_FIELDS, format_waypoints, mission_problem

from .. import readers
from ..catalog import VARIANTS
from ..errors import ScenarioError, UnitError
from ..quantities import convert

GUIDANCE, VARIANT = "guidance", "waypoints"
UNITS = dict(zip(WAYPOINT_FIELDS, ("m", "m", "m", "m/s")))
CROSS_TRACK, REACHED = f"{GUIDANCE}.cross_track_error", f"{GUIDANCE}.waypoints_reached"
LIMITS = ("max_depth", "max_speed")  # the guidance parameters a mission is checked against


def read_waypoint(where, entry):
    """One waypoint, a table/dict or a 4-sequence, as (north, east, depth, speed) in SI."""
    if not isinstance(entry, dict):
        if isinstance(entry, (str, bytes)) or not hasattr(entry, "__len__") or len(entry) != len(WAYPOINT_FIELDS):
            raise ScenarioError(f"{where}: {entry!r} must be a table with {', '.join(WAYPOINT_FIELDS)} "
                                "or a sequence of those 4 values")
        entry = dict(zip(WAYPOINT_FIELDS, entry))
    readers.refuse_unknown_keys(where, entry, set(WAYPOINT_FIELDS))
    missing = [key for key in WAYPOINT_FIELDS if key not in entry]
    if missing:
        raise ScenarioError(f"{where}: {', '.join(missing)} is required (a waypoint has {', '.join(WAYPOINT_FIELDS)})")
    try:
        return tuple(convert(entry[key], UNITS[key], f"{where}: {key}") if isinstance(entry[key], str)
                     else readers.number(f"{where}: {key} = {entry[key]!r}", entry[key]) for key in WAYPOINT_FIELDS)
    except UnitError as error:  # a mission is a scenario's: refused as the scenario is
        raise ScenarioError(str(error)) from None


def mission_metrics(count):
    """The metrics of a mission of ``count`` waypoints (``count - 1`` legs)."""
    running = [REACHED, float(count - 1)]
    return ([{"name": "cross-track error RMS", "kind": "rms", "signal": CROSS_TRACK, "while_below": running,
              "unit": "m"},
             {"name": "cross-track error max", "kind": "max_abs", "signal": CROSS_TRACK, "while_below": running,
              "unit": "m"}]
            + [{"name": f"leg {leg} time", "kind": "leg_time", "signal": REACHED, "leg": leg, "unit": "s"}
               for leg in range(1, count)]
            + [{"name": "waypoints reached", "kind": "final_value", "signal": REACHED, "out_of": count - 1}])


def _limits(scenario):
    """{max_depth, max_speed} the run's waypoint guidance starts with: the scenario's
    start values over its parameter set's."""
    specs = VARIANTS[GUIDANCE][VARIANT].slave_class().specs
    limits = {}
    for name in LIMITS:
        key = f"{GUIDANCE}.{name}"
        value = scenario.parameters.get(key, specs[name].values.get(scenario.parameter_set, specs[name].default))
        limits[name] = convert(value, specs[name].unit, key) if isinstance(value, str) else float(value)
    return limits


def set_mission(scenario, entries, where):
    """Give ``scenario`` the mission ``entries`` (``where`` names them in messages: the file's
    ``[[waypoint]]`` or the API's argument): one clear ScenarioError naming the waypoint,
    the key and the value at fault, before anything is built."""
    if isinstance(entries, (str, bytes, dict)) or not hasattr(entries, "__iter__"):
        raise ScenarioError(f"{where}: expected a list of waypoints, not {entries!r}")
    points = [read_waypoint(f"{where} #{number}", entry) for number, entry in enumerate(entries, start=1)]
    chosen = scenario.use.setdefault(GUIDANCE, VARIANT)
    if chosen in VARIANTS[GUIDANCE] and chosen != VARIANT:
        raise ScenarioError(f"{where}: a mission needs the {VARIANT} guidance, not use.{GUIDANCE} = {chosen!r}")
    if chosen == VARIANT:  # a user's own guidance FMU checks its mission itself
        limits = _limits(scenario)
        problem = mission_problem(points, limits["max_depth"], limits["max_speed"])
        if problem:
            number, key, reason = problem
            if number is None:
                raise ScenarioError(f"{where}: {reason}")
            value = points[number - 1][WAYPOINT_FIELDS.index(key)]
            raise ScenarioError(f"{where} #{number}: {key} = {value:g} {UNITS[key]}: {reason}")
    stale = {metric["name"] for metric in mission_metrics(len(scenario.waypoints))} if scenario.waypoints else set()
    scenario.metrics = [metric for metric in scenario.metrics if metric["name"] not in stale]
    scenario.waypoints = points
    scenario.parameters[f"{GUIDANCE}.waypoints"] = format_waypoints(points)
    scenario.sources[f"{GUIDANCE}.waypoints"] = where
    scenario.metrics += mission_metrics(len(points))
    return scenario
