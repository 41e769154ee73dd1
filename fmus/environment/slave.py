"""pythonfmu slave of the environment (model in ``model.py``): no inputs, the current out."""
from ..common.slave import BlockSlave, Port
from .model import OUTPUT_NAMES, SPECS, TUNABLE, Current

OUTPUTS = tuple(Port(name, "m/s", f"water current velocity towards {word}, earth axes (uniform)")
                for name, word in zip(OUTPUT_NAMES, ("north", "east", "down")))


class EnvironmentSlave(BlockSlave):
    """The water around the vehicle: a uniform current, mean plus Gauss-Markov fluctuation."""

    description = ("Water current around the vehicle, uniform, in earth axes: a mean plus a seeded "
                   "first-order Gauss-Markov fluctuation per axis, sampled and held (still water by default)")
    specs = SPECS
    inputs = ()
    outputs = OUTPUTS

    def make_model(self, values):
        return Current(**values)

    def _retune(self):
        # a tunable mean set between steps acts at once: the outputs follow it
        changed = self.changed_tunables(TUNABLE)
        if changed:
            self.model.retune(changed)

    def evaluate(self, initializing):
        self._retune()
        return self.model.outputs()

    def advance(self, t, h):
        self._retune()
        if self.model.start is None:
            self.model.advance_to(t)
        self.model.advance_to(t + h)
