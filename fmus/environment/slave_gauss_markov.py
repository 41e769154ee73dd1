"""pythonfmu slave of the Gauss-Markov current (model in ``model_gauss_markov.py``): the environment's connectors."""
from .model_gauss_markov import SPECS, GaussMarkovCurrent
from .slave import EnvironmentSlave


class GaussMarkovCurrentSlave(EnvironmentSlave):
    """A uniform current with a seeded first-order Gauss-Markov fluctuation on every axis."""

    description = ("Water current around the vehicle, uniform: a mean plus a seeded first-order Gauss-Markov "
                   "fluctuation per axis (0.05 m/s horizontal, 0.005 m/s vertical, 30 s correlation by default)")
    specs = SPECS

    def make_model(self, values):
        return GaussMarkovCurrent(**values)
