"""Toy FMU for tests/test_master.py: a static gain y = k u, with its direct feedthrough declared
(y depends on u) so that two of them in a ring make an algebraic loop."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class UuvTestGain(Fmi2Slave):
    """Toy static gain y = k u (direct feedthrough)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 0.5
        self.u = 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=self.output))

    def output(self):
        return self.k * self.u

    def do_step(self, current_time, step_size):
        return True

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        names = [v.get("name") for v in root.find("ModelVariables")]
        for unknown in root.iter("Unknown"):
            unknown.set("dependencies", str(names.index("u") + 1))  # FMI indices count from 1
        return root
