"""Toy FMU for tests/test_master.py: a source whose output is the time at the end of each step,
y(t_{n+1}) = t_n + h; no inputs."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class UuvTestRampSource(Fmi2Slave):
    """Toy source: output y = time at the end of the step."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = current_time + step_size
        return True

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        for unknown in root.iter("Unknown"):
            unknown.set("dependencies", "")  # y is a function of time only
        return root
