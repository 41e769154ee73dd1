"""A mission's plan view beside a run's panels: the north-east track, the waypoints and
their circles of acceptance, as a map (east to the right, north up, equal scales).

:func:`beside` widens the figure of :mod:`cosim.runner.plots` and draws the plan view in
the new right half when the run flew a mission (its scenario has waypoints) and recorded
the vehicle's position; any other figure is left as it is.
"""
from ..catalog import VARIANTS

POSITION = ("vehicle.x", "vehicle.y")      # north, east (m)
RADIUS = "guidance.acceptance_radius"      # a parameter: its value in the run, from the scenario's start values
PLAN_WIDTH = 0.40                          # of the widened figure


def acceptance_radius(result):
    """The run's circle-of-acceptance radius (m): the scenario's start value, else the
    built-in waypoint guidance's value in the run's parameter set; None for a user's own
    guidance FMU that was given none."""
    value = result.scenario.parameters.get(RADIUS)
    if value is None and result.variants.get("guidance") == "waypoints":
        spec = VARIANTS["guidance"]["waypoints"].slave_class().specs["acceptance_radius"]
        value = spec.values.get(result.scenario.parameter_set, spec.default)
    return None if value is None else float(value)


def beside(made, result):
    """Draw the plan view of ``result`` to the right of the figure ``made``; returns the
    new axis, or None when the run has no mission or no recorded position."""
    data, points = result.results, result.scenario.waypoints
    if not points or not all(name in data.dtype.names for name in POSITION):
        return None
    width, height = made.get_size_inches()
    made.set_size_inches(2 * width, height)
    for axis in made.axes:  # the panels keep their size, in the left half
        box = axis.get_position()
        axis.set_position([box.x0 / 2, box.y0, box.width / 2, box.height])
    axis = made.add_axes([0.55, 0.1, PLAN_WIDTH, 0.8])
    _draw_plan(axis, data, points, acceptance_radius(result))
    return axis


def _draw_plan(axis, data, points, radius):
    import matplotlib.patches as patches

    north, east = data[POSITION[0]], data[POSITION[1]]
    axis.plot(east, north, label="track")
    axis.plot([p[1] for p in points], [p[0] for p in points], "--o", color="tab:orange", markersize=4,
              label="legs and waypoints")
    for number, (wp_north, wp_east, _, _) in enumerate(points):
        if radius:
            axis.add_patch(patches.Circle((wp_east, wp_north), radius, fill=False, linestyle=":",
                                          color="tab:green", label="circle of acceptance" if number == 0 else None))
        axis.annotate(str(number), (wp_east, wp_north), textcoords="offset points", xytext=(4, 4), fontsize=7)
    axis.plot(east[0], north[0], "k^", markersize=6, label="start")
    axis.set_aspect("equal", adjustable="datalim")
    axis.set_xlabel("east (m)")
    axis.set_ylabel("north (m)")
    axis.set_title("plan view", fontsize=9)
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=7, loc="best")
