"""Gen2 fin controller: depth/pitch/roll law (7) to the stroke biases and the
heading law (8) to the curvatures, sampled every Ts and held.

Depth, eq. (7) of the paper, Phi in deg, z in m, angles in rad (SI gains)::

    base = K_z (z_com - z),  pitch = K_q q + K_theta theta,  roll = K_p p + K_phi phi
    Phi_LF = base + pitch + roll      Phi_RF = base + pitch - roll
    Phi_LB = base - pitch + roll      Phi_RB = base - pitch - roll

Heading, law (8), lost from the paper's text and rebuilt from its description
(curvature as a function of forward speed, yaw rate and heading error)::

    e      = wrap(psi_com - psi) in (-pi, pi]
    delta  = clip(K_psi e - K_r r, -kappa_turn, kappa_turn)
    kappa0 = kappa_hover + (1 - kappa_hover) clip(u_com / u_max, 0, 1)
    kappa_L = clip(kappa0 + delta, 0, 1),  kappa_R = clip(kappa0 - delta, 0, 1)

kappa0 is the forward-speed feed-forward (the vehicle has no speed sensor):
zero net thrust in hover, full forward gait at u_max. The differential delta
turns the vehicle: more curvature on the left pushes the nose to starboard.
With kappa_turn = kappa_balance - kappa_hover a saturated turn in hover is the
paper's yaw test gait (left forward at kappa_balance, right full reverse).
Every Phi saturates at +-Phi_max. In open-loop mode the commands come from
the *_cmd inputs, saturated the same way.

The set points are the tunable parameters z_com, psi_com, u_com unless the
input ``guided`` is 1 (above one half): then they are the inputs z_cmd,
psi_cmd, u_cmd, the commands of a guidance block (fmus/guidance). With
guided = 0 (its start value, and what the set-point guidance outputs) the
inputs are not read at all, so a standalone controller, the single-FMU build
and every schedule of z_com keep the parameters' behaviour exactly.
"""
import math
from pathlib import Path

from ..common.parameters import DEFAULT_SET, load_specs, resolve
from ..common.sampling import SampleClock

PARAMETER_FILE = Path(__file__).with_name("parameters.json")
SPECS = load_specs(PARAMETER_FILE)

FIN_NAMES = ("LF", "LB", "RF", "RB")
# the inputs' and outputs' names, made once: a step looks them up, not builds them
STROKE_BIAS_NAMES = tuple(f"Phi_bias_{fin}" for fin in FIN_NAMES)
CURVATURE_NAMES = tuple(f"kappa_{fin}" for fin in FIN_NAMES)
STROKE_COMMAND_NAMES = tuple(f"Phi_cmd_{fin}" for fin in FIN_NAMES)
CURVATURE_COMMAND_NAMES = tuple(f"kappa_cmd_{fin}" for fin in FIN_NAMES)
LEFT = (True, True, False, False)


def clip(value, low, high):
    """value limited to [low, high]."""
    return min(high, max(low, value))


def wrap_angle(angle):
    """Angle wrapped to (-pi, pi], rad."""
    return math.pi - (math.pi - angle) % (2.0 * math.pi)


class Controller:
    """Sampled depth and heading controller; parameters in ``parameters.json``."""

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        self.params = resolve(self.specs, overrides, parameter_set)
        self.clock = SampleClock()
        self.stroke_bias = (0.0,) * len(FIN_NAMES)
        self.curvature = (float(self.params["kappa_hover"]),) * len(FIN_NAMES)

    def retune(self, values):
        """Change tunable parameters (gains, set points) during a run."""
        self.params = resolve(self.specs, dict(self.params, **values))

    def depth_law(self, z, phi, theta, p, q, z_com):
        """Eq. (7): stroke biases (deg) for LF LB RF RB, saturated at Phi_max."""
        k = self.params
        base = k["K_z"] * (z_com - z)
        pitch = k["K_q"] * q + k["K_theta"] * theta
        roll = k["K_p"] * p + k["K_phi"] * phi
        phi_bias = (base + pitch + roll,    # LF
                    base - pitch + roll,    # LB
                    base + pitch - roll,    # RF
                    base - pitch - roll)    # RB
        return tuple(clip(phi, -k["Phi_max"], k["Phi_max"]) for phi in phi_bias)

    def heading_law(self, psi, r, psi_com, u_com):
        """Law (8): curvatures for LF LB RF RB in [0, 1]."""
        k = self.params
        delta = clip(k["K_psi"] * wrap_angle(psi_com - psi) - k["K_r"] * r, -k["kappa_turn"], k["kappa_turn"])
        kappa0 = k["kappa_hover"] + (1.0 - k["kappa_hover"]) * clip(u_com / k["u_max"], 0.0, 1.0)
        return tuple(clip(kappa0 + delta if left else kappa0 - delta, 0.0, 1.0) for left in LEFT)

    def open_loop(self, stroke_bias_cmd, curvature_cmd):
        """Open-loop mode: the commands, saturated as the closed loop's."""
        limit = self.params["Phi_max"]
        return (tuple(clip(float(phi), -limit, limit) for phi in stroke_bias_cmd),
                tuple(clip(float(kappa), 0.0, 1.0) for kappa in curvature_cmd))

    def set_points(self, u):
        """(z_com, psi_com, u_com): the guidance's commands in ``u`` if ``u["guided"]`` is
        above one half, else the tunable parameters."""
        if u.get("guided", 0.0) > 0.5:
            return u["z_cmd"], u["psi_cmd"], u["u_cmd"]
        k = self.params
        return k["z_com"], k["psi_com"], k["u_com"]

    def compute(self, u):
        """Fin commands from the input dict ``u`` (sensor readings, open-loop
        commands, guidance commands)."""
        k = self.params
        if k["open_loop"]:
            return self.open_loop([u[name] for name in STROKE_COMMAND_NAMES],
                                  [u[name] for name in CURVATURE_COMMAND_NAMES])
        z_com, psi_com, u_com = self.set_points(u)
        return (self.depth_law(u["depth"], u["roll"], u["pitch"], u["p"], u["q"], z_com),
                self.heading_law(u["heading"], u["r"], psi_com, u_com))

    def sample(self, t, u):
        """At a sample instant (every Ts from the first call) recompute the held commands."""
        if self.clock.due(t, self.params["Ts"]):
            self.stroke_bias, self.curvature = self.compute(u)
        return self.outputs()

    def outputs(self):
        out = {}
        for bias_name, curvature_name, bias, curvature in zip(STROKE_BIAS_NAMES, CURVATURE_NAMES,
                                                              self.stroke_bias, self.curvature):
            out[bias_name] = float(bias)
            out[curvature_name] = float(curvature)
        return out
