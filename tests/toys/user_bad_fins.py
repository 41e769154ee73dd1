"""Toy FMU for tests/test_variants.py: a user's fins with the wrong interface, which the build
must refuse with one line per mismatch."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class UserBadFins(Fmi2Slave):
    """Fins with the wrong interface: a unit, a causality and a variable wrong."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.X = 0.0
        self.U = 0.0
        self.register_variable(Real("X", causality=Fmi2Causality.output))
        self.register_variable(Real("U", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        return True
