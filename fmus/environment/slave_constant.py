"""pythonfmu slave of the constant current (model in ``model_constant.py``): the environment's connectors."""
from .model_constant import SPECS, ConstantCurrent
from .slave import EnvironmentSlave


class ConstantCurrentSlave(EnvironmentSlave):
    """A steady uniform current (0.2 m/s towards north by default)."""

    description = ("Water current around the vehicle, uniform and constant in earth axes "
                   "(0.2 m/s towards north by default)")
    specs = SPECS

    def make_model(self, values):
        return ConstantCurrent(**values)
