"""Slave of the sensor suite (model in ``model.py``)."""
from ..common.slave import BlockSlave, Port
from .model import SPECS, Sensors

TRUTH_INPUTS = (
    Port("p", "rad/s", "true roll rate"), Port("q", "rad/s", "true pitch rate"),
    Port("r", "rad/s", "true yaw rate"),
    Port("fx", "m/s2", "true specific force along body x"),
    Port("fy", "m/s2", "true specific force along body y"),
    Port("fz", "m/s2", "true specific force along body z", start=-9.81),
    Port("psi", "rad", "true heading (yaw angle)"),
    Port("depth", "m", "true depth of the sensor"))

OUTPUTS = (
    Port("gyro_p", "rad/s", "gyro roll rate (ITG-3200)"),
    Port("gyro_q", "rad/s", "gyro pitch rate"),
    Port("gyro_r", "rad/s", "gyro yaw rate"),
    Port("acc_x", "m/s2", "accelerometer specific force along x (ADXL345)"),
    Port("acc_y", "m/s2", "accelerometer specific force along y"),
    Port("acc_z", "m/s2", "accelerometer specific force along z (-g at rest)"),
    Port("heading", "rad", "compass heading in [0, 2 pi) (HMC5343)"),
    Port("depth_m", "m", "pressure-derived depth (P51 through the 10-bit ADC)"),
    Port("roll", "rad", "roll angle from the accelerometer's gravity vector"),
    Port("pitch", "rad", "pitch angle from the accelerometer's gravity vector"))


class SensorsSlave(BlockSlave):
    """Gyro, accelerometer, compass and depth sensor, each sampled at its own period."""

    description = ("Gen2 sensors: gyro, accelerometer, compass, pressure depth; sampled, with optional noise, "
                   "bias, quantization")
    specs = SPECS
    inputs = TRUTH_INPUTS
    outputs = OUTPUTS

    def make_model(self, values):
        return Sensors(**values)

    def evaluate(self, initializing):
        if initializing:  # the first sample: taken at the start time from the initial truth
            return self.make_model(dict(self.parameters)).sample(0.0, self.input_values)
        return self.model.held

    def advance(self, t, h):
        self.model.sample(t, self.input_values)
