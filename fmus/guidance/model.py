"""Set-point guidance: the controller flies its own set points (the closed loop of Fig. 7).

This guidance block commands nothing: it tells the controller, through its output
``guided = 0``, to keep the set points it holds as tunable parameters (``z_com``,
``psi_com``, ``u_com``: the scenarios' schedules, the parameter sets, a standalone
controller and the single-FMU build all set them there). Its command outputs are
zero and ignored. So the closed loop with this block is the loop without it, to
the last bit, under either co-simulation algorithm: a schedule's change of
``controller.z_com`` reaches the controller at the communication point it falls
on, as before. The waypoint variant (``model_waypoints.py``) outputs ``guided = 1``
and its line-of-sight commands.
"""
from pathlib import Path

from ..common.parameters import DEFAULT_SET, load_specs, resolve

PARAMETER_FILE = Path(__file__).with_name("parameters.json")
SPECS = load_specs(PARAMETER_FILE)

COMMAND_NAMES = ("z_cmd", "psi_cmd", "u_cmd")


class SetPoints:
    """No commands: the controller's own set points rule (``guided`` = 0)."""

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        self.params = resolve(self.specs, overrides, parameter_set)

    def sample(self, t, north, east):
        """Nothing to follow: the outputs stay the same whatever the position."""
        return self.outputs()

    def outputs(self):
        return dict(dict.fromkeys(COMMAND_NAMES, 0.0), guided=0.0)
