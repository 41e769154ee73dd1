"""Slave of the waypoint guidance (model in ``model_waypoints.py``): the set-point
guidance's connectors, and what a mission engineer reads besides."""
from ..common.slave import Port
from .model_waypoints import SPECS, WaypointGuidance
from .slave import COMMAND_OUTPUTS, GuidanceSlave

MISSION_OUTPUTS = (Port("cross_track_error", "m", "distance off the active leg, > 0 to its right"),
                   Port("waypoints_reached", "1", "waypoints reached after the first"))


class WaypointGuidanceSlave(GuidanceSlave):
    """Line-of-sight guidance along the legs of a waypoint list, sampled every Ts."""

    description = ("Gen2 guidance, waypoints: lookahead-based line-of-sight steering (optional integral LOS) "
                   "along straight legs, circle-of-acceptance switching; depth and speed of each waypoint")
    specs = SPECS
    outputs = COMMAND_OUTPUTS + MISSION_OUTPUTS

    def make_model(self, values):
        return WaypointGuidance(**values)
