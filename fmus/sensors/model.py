"""The Gen2 sensor suite: three-axis gyro, three-axis accelerometer, compass
and pressure depth sensor, each sampled and held at its own period.

Measurement models (body axes, SI):

    gyro      omega_m = Q(omega + b_g + n_g)                 rad/s
    accel     f_m = Q(f + b_a + n_a), f = a - R^T [0 0 g] the specific force   m/s^2
    compass   psi_m = Q(atan2 of the horizontal field with a hard-iron offset + n_c)   rad in [0, 2 pi)
    depth     z_m = Q(z + n_z)                                m
    tilt      phi_m = atan2(-f_y, -f_z), theta_m = atan2(f_x, hypot(f_y, f_z))  from f_m

Q rounds to the resolution (0 = none) and clips to the range (0 = none); n
is white noise of standard deviation density * sqrt(1 / (2 T)) (the sampled
band up to Nyquist), drawn by the standard library's ``random.Random`` (Mersenne
Twister, Box-Muller ``gauss``), one generator per channel seeded by ``seed`` and
the channel's name.
With every noise, bias, resolution and hard-iron parameter at 0 (the default)
the sensors are ideal: exact values, sampled and held.
"""
import math
import random
from pathlib import Path

from ..common.parameters import DEFAULT_SET, load_specs, resolve
from ..common.sampling import SampleClock

PARAMETER_FILE = Path(__file__).with_name("parameters.json")
SPECS = load_specs(PARAMETER_FILE)

CHANNELS = ("gyro", "accel", "compass", "depth")
PERIOD_NAMES = {channel: f"T_{channel}" for channel in CHANNELS}  # each channel's sample-period parameter
OUTPUT_NAMES = ("gyro_p", "gyro_q", "gyro_r", "acc_x", "acc_y", "acc_z",
                "heading", "depth_m", "roll", "pitch")


def quantize(value, resolution, full_range):
    """Round to ``resolution`` and clip to +-``full_range`` (0 disables either)."""
    value = float(value)
    if resolution > 0:
        value = round(value / resolution) * resolution  # half to even, as numpy's round
    if full_range > 0:
        value = min(full_range, max(-full_range, value))
    return value


def channel_generator(seed, channel):
    """The noise generator of one channel: Mersenne Twister seeded by the seed and the channel's
    name (a str seed is hashed by SHA-512: the same stream on every platform and run)."""
    return random.Random(f"{int(seed)}:{channel}")


class Sensors:
    """Sampled sensor models; parameters in ``parameters.json``.

    ``sample(t, truth)`` takes the true motion as a dict with keys
    p q r fx fy fz psi depth and updates the held measurements of
    every channel whose sample instant has come.
    """

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        self.params = p = resolve(self.specs, overrides, parameter_set)
        self.rng = {name: channel_generator(p["seed"], name) for name in CHANNELS}
        self.clocks = {name: SampleClock() for name in CHANNELS}
        self.held = dict.fromkeys(OUTPUT_NAMES, 0.0)

    def _noise(self, channel, density, count=1):
        """``count`` white-noise samples of the channel (no draw at all when density is 0)."""
        if density <= 0:
            return (0.0,) * count
        sigma = density * math.sqrt(1.0 / (2.0 * self.params[PERIOD_NAMES[channel]]))
        gauss = self.rng[channel].gauss
        return tuple([gauss(0.0, sigma) for _ in range(count)])

    def _due(self, channel, t):
        """True when ``t`` is at or past the channel's next sample instant."""
        return self.clocks[channel].due(t, self.params[PERIOD_NAMES[channel]])

    def measure_gyro(self, omega):
        p = self.params
        noise = self._noise("gyro", p["gyro_noise_density"], 3)
        bias, resolution, full_range = p["gyro_bias"], p["gyro_resolution"], p["gyro_range"]
        return tuple([quantize(x + bias + n, resolution, full_range) for x, n in zip(omega, noise)])

    def measure_accel(self, specific_force):
        p = self.params
        noise = self._noise("accel", p["accel_noise_density"], 3)
        bias, resolution, full_range = p["accel_bias"], p["accel_resolution"], p["accel_range"]
        return tuple([quantize(x + bias + n, resolution, full_range) for x, n in zip(specific_force, noise)])

    def measure_heading(self, psi):
        p = self.params
        # horizontal Earth field (unit) in the levelled body frame plus a body-fixed hard-iron offset
        field_x = math.cos(psi) + p["compass_hard_iron_x"]
        field_y = -math.sin(psi) + p["compass_hard_iron_y"]
        heading = math.atan2(-field_y, field_x) + self._noise("compass", p["compass_noise_density"])[0]
        heading = quantize(heading, p["compass_resolution"], 0.0)
        heading %= 2.0 * math.pi
        # a tiny negative angle (e.g. psi = 2 pi, atan2 -> -2.4e-16) rounds up to exactly 2 pi
        return heading if heading < 2.0 * math.pi else 0.0

    def measure_depth(self, depth):
        p = self.params
        return quantize(depth + self._noise("depth", p["depth_noise_density"])[0], p["depth_resolution"], 0.0)

    def sample(self, t, truth):
        """Update the held outputs for the channels due at time t (s); returns them."""
        if self._due("gyro", t):
            omega = self.measure_gyro((truth["p"], truth["q"], truth["r"]))
            self.held.update(gyro_p=omega[0], gyro_q=omega[1], gyro_r=omega[2])
        if self._due("accel", t):
            f = self.measure_accel((truth["fx"], truth["fy"], truth["fz"]))
            self.held.update(acc_x=f[0], acc_y=f[1], acc_z=f[2],
                             roll=math.atan2(-f[1], -f[2]),
                             pitch=math.atan2(f[0], math.hypot(f[1], f[2])))
        if self._due("compass", t):
            self.held["heading"] = self.measure_heading(truth["psi"])
        if self._due("depth", t):
            self.held["depth_m"] = self.measure_depth(truth["depth"])
        return dict(self.held)  # floats: quantize and atan2 make nothing else
