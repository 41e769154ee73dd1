"""Toy FMU for tests/test_master.py: a forward-Euler integrator, x += u h with the input u held
over the step; x is a state, so it has no direct feedthrough from u."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class UuvTestAccumulator(Fmi2Slave):
    """Toy integrator (forward Euler): x += u h; x does not depend directly on u."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.x = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.x += self.u * step_size
        return True

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        for unknown in root.iter("Unknown"):
            unknown.set("dependencies", "")  # a state: the input acts only through the step
        return root
