"""Child process: fmpy.simulate_fmu on Gen2Uuv.fmu as a single-FMU user runs it, the dive's
resurfacing command (controller.z_com = 0 at 30 s) given as an input table.

usage: simulate_system_fmu.py FMU OUT.npy [START_VALUES_JSON]

Writes the recorded time and vehicle.depth to OUT.npy, and the wall time of the simulation
on stdout. A process of its own: the way an importing tool loads the FMU, apart from our
master's FMUs in the test process."""
import json
import sys
import time

import fmpy
import numpy as np

RESURFACING_TIME = 30.0


def resurfacing_input(z_com):
    """controller.z_com held at ``z_com``, stepped to 0 at 30 s (two rows at one time: a step)."""
    return np.array([(0.0, z_com), (RESURFACING_TIME, z_com), (RESURFACING_TIME, 0.0), (60.0, 0.0)],
                    dtype=[("time", float), ("controller.z_com", float)])


def main(fmu, out, start_values):
    z_com = start_values.pop("controller.z_com", 0.4)
    started = time.perf_counter()
    result = fmpy.simulate_fmu(fmu, stop_time=60.0, output_interval=0.01, input=resurfacing_input(z_com),
                               start_values=start_values, output=["vehicle.depth"])
    print(f"{time.perf_counter() - started:.3f}")
    np.save(out, np.column_stack([result["time"], result["vehicle.depth"]]))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], json.loads(sys.argv[3]) if len(sys.argv) > 3 else {})
