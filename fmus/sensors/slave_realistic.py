"""Slave of the realistic sensors (model in ``model_realistic.py``).

Same connectors as the ideal sensors; only the parameter defaults (the
data-sheet values of ``parameters_realistic.json``) differ.
"""
from .model_realistic import SPECS, RealisticSensors
from .slave import SensorsSlave


class RealisticSensorsSlave(SensorsSlave):
    """Gyro, accelerometer, compass and depth sensor with data-sheet noise, bias and quantization."""

    description = ("Gen2 sensors, realistic: data-sheet resolution, range, noise and bias of the ITG-3200 gyro, "
                   "ADXL345 accelerometer, HMC6343 compass and P51 depth sensor through a 10-bit ADC, "
                   "each sampled at its own period, noise seeded (same seed, same run)")
    specs = SPECS

    def make_model(self, values):
        return RealisticSensors(**values)
