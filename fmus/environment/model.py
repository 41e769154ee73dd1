"""The water around the vehicle: a uniform current in earth (NED) axes, sampled and held.

Per axis a in (N, E, D), in m/s:

    c_a(t) = mean_a + x_a(t)

x_a is a first-order Gauss-Markov process (the model of a slowly varying
current in Fossen 2011, ch. 8), the stationary solution of

    x' = -x / tau_c + w,   w white noise,   E[x^2] = sigma_a^2,   E[x(t) x(t + s)] = sigma_a^2 exp(-|s| / tau_c)

taken on the sample grid t0 + k T_sample and held in between, with the exact
discretisation of that equation,

    x_(k+1) = r x_k + sigma_a sqrt(1 - r^2) n_k,   r = exp(-T_sample / tau_c),   n_k ~ N(0, 1)

so the samples have the process's variance and correlation exactly, and
x_0 ~ N(0, sigma_a^2): the current is stationary from the start. Each axis
draws from its own stream of the standard library's ``random.Random`` (Mersenne
Twister, Box-Muller ``gauss``) seeded by ``seed`` and the axis, and every sample
instant is drawn whatever the communication step: the same seed gives the
same current at any step. With every sigma_a = 0 the current is exactly the
mean, and with the means at 0 (the default) the water is still and the block
outputs exact zeros. The means are tunable: a scenario can change the mean
current during a run (the fluctuation carries on).
"""
import math
import random
from pathlib import Path

from ..common.parameters import DEFAULT_SET, load_specs, resolve

PARAMETER_FILE = Path(__file__).with_name("parameters.json")
SPECS = load_specs(PARAMETER_FILE)

AXES = ("N", "E", "D")
OUTPUT_NAMES = tuple(f"current_{axis}" for axis in AXES)
MEAN_NAMES = tuple(f"mean_{axis}" for axis in AXES)
TUNABLE = tuple(name for name, spec in SPECS.items() if spec.variability == "tunable")


class Current:
    """A uniform water current, mean plus first-order Gauss-Markov fluctuation per axis;
    parameters in ``parameters.json``. Raises ValueError naming the parameter and
    value when one is out of range."""

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        self.params = p = resolve(self.specs, overrides, parameter_set)
        self.sigma = [p[f"sigma_{axis}"] for axis in AXES]
        # the correlation of successive samples and the innovation's standard deviation
        self.correlation = math.exp(-p["T_sample"] / p["tau_c"])
        self.innovation = [s * math.sqrt(1.0 - self.correlation ** 2) for s in self.sigma]
        # a str seed is hashed by SHA-512: the same stream on every platform and run
        self.rng = [random.Random(f"{int(p['seed'])}:{axis}") for axis in AXES]
        self.fluctuation = [s * g.gauss(0.0, 1.0) for s, g in zip(self.sigma, self.rng)]
        self.start = None      # t0 of the sample grid: the time of the first advance
        self.samples = 0       # samples drawn after x_0

    def retune(self, values):
        """Change the tunable means during a run; the fluctuation carries on."""
        self.params = resolve(self.specs, dict(self.params, **values))

    def advance_to(self, t):
        """Draw every sample instant t0 + k T_sample up to ``t`` (s), so the held value at
        t is the sample of the last instant at or before t (whatever the step)."""
        if self.start is None:
            self.start = t
        period = self.params["T_sample"]
        due = math.floor((t - self.start) / period + 1e-9)
        r = self.correlation
        while self.samples < due:
            self.samples += 1
            self.fluctuation = [r * x + s * g.gauss(0.0, 1.0)
                                for x, s, g in zip(self.fluctuation, self.innovation, self.rng)]

    def velocity(self):
        """The current now, [N, E, D] in m/s (earth axes)."""
        return [self.params[name] + x for name, x in zip(MEAN_NAMES, self.fluctuation)]

    def outputs(self):
        """Everything the FMU outputs, as a dict of floats (SI)."""
        return dict(zip(OUTPUT_NAMES, self.velocity()))
